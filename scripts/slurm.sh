#!/usr/bin/env bash
# A one-node Slurm cluster on this machine, for the batch tests and for trying deploy/slurm/.
#
#   bash scripts/slurm.sh install   # apt-get install slurm-wlm munge (Debian 12: Slurm 22.05), as root or with sudo
#   bash scripts/slurm.sh start     # install if missing, then start munged, slurmctld, slurmd; wait until the node is idle
#   bash scripts/slurm.sh status    # exit 0 when the cluster answers and its node is up
#   bash scripts/slurm.sh stop      # stop what `start` started, by PID
#   bash scripts/slurm.sh env       # print `export SLURM_CONF=…` for sbatch/squeue in this shell
#
# Everything lives in $ELLITRACK_SLURM_DIR (default /tmp/ellitrack-slurm): slurm.conf, state,
# spool, logs, PID files and jobcomp.txt (one line per finished job and array task, with its exit
# code: accounting is off, so `sacct` knows nothing). Nothing is written to /etc/slurm; the Slurm
# commands find the config through SLURM_CONF. Needs root: slurmd must be able to start jobs as
# any user, and apt starts no services here, so each daemon is started by hand.
#
# Choices, measured on Debian 12 machines without systemd or a writable cgroup tree:
# proctrack/linuxproc and task/none (no cgroups), select/cons_tres with CR_CPU, the node at
# 127.0.0.1 with this machine's CPUs and 90% of its memory (so `--mem` requests are checked),
# SlurmUser=root, no accounting, jobcomp/filetxt.
set -euo pipefail

dir="${ELLITRACK_SLURM_DIR:-/tmp/ellitrack-slurm}"
ctld_port="${ELLITRACK_SLURMCTLD_PORT:-6817}"
slurmd_port="${ELLITRACK_SLURMD_PORT:-6818}"
conf="$dir/slurm.conf"
export SLURM_CONF="$conf"

say() { echo "slurm.sh: $*" >&2; }
die() { say "$*"; exit 1; }

have_packages() {
  command -v slurmctld >/dev/null 2>&1 && command -v slurmd >/dev/null 2>&1 \
    && command -v munged >/dev/null 2>&1 && command -v sbatch >/dev/null 2>&1
}

install() {
  have_packages && return 0
  command -v apt-get >/dev/null 2>&1 || die "slurm-wlm and munge are missing and there is no apt-get here"
  local sudo=""
  if [ "$(id -u)" -ne 0 ]; then
    command -v sudo >/dev/null 2>&1 || die "need root or sudo to install slurm-wlm and munge"
    sudo="sudo"
  fi
  say "installing slurm-wlm munge"
  export DEBIAN_FRONTEND=noninteractive
  $sudo apt-get update -qq
  $sudo apt-get install -y -qq --no-install-recommends slurm-wlm munge >/dev/null
}

alive() { [ -n "${1:-}" ] && kill -0 "$1" 2>/dev/null; }
pid_of() { [ -f "$1" ] && cat "$1" 2>/dev/null || true; }

status() {
  [ -f "$conf" ] || return 1
  alive "$(pid_of "$dir/slurmctld.pid")" || return 1
  alive "$(pid_of "$dir/slurmd.pid")" || return 1
  local state
  state="$(sinfo -h -N -o '%T' 2>/dev/null | head -1)" || return 1
  case "$state" in idle*|mix*|alloc*|completing*) return 0 ;; *) return 1 ;; esac
}

write_conf() {
  local host cpus mem_mb
  host="$(hostname -s)"
  cpus="$(nproc)"
  mem_mb="$(awk '/^MemTotal:/ { printf "%d", $2 / 1024 * 0.9 }' /proc/meminfo)"
  mkdir -p "$dir/state" "$dir/spool" "$dir/log"
  cat >"$conf.tmp" <<EOF
# Written by scripts/slurm.sh: a one-node cluster for tests (see the script's header).
ClusterName=ellitrack
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/filetxt
JobCompLoc=$dir/jobcomp.txt
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
MpiDefault=none
ReturnToService=2
SchedulerType=sched/backfill
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem_mb State=UNKNOWN
PartitionName=main Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
  mv "$conf.tmp" "$conf"
}

start_munge() {
  # One munged per machine: reuse a running one (and leave it running on stop).
  if munge -n </dev/null 2>/dev/null | unmunge >/dev/null 2>&1; then
    return 0
  fi
  [ -f /etc/munge/munge.key ] || { mungekey --create --keyfile=/etc/munge/munge.key && chown munge:munge /etc/munge/munge.key && chmod 400 /etc/munge/munge.key; }
  mkdir -p /run/munge /var/log/munge /var/lib/munge
  chown munge:munge /run/munge /var/log/munge /var/lib/munge
  chmod 755 /run/munge
  runuser -u munge -- munged --pid-file=/run/munge/munged.pid
  cp /run/munge/munged.pid "$dir/munged.pid"
  local i
  for i in $(seq 50); do
    munge -n </dev/null 2>/dev/null | unmunge >/dev/null 2>&1 && return 0
    sleep 0.1
  done
  die "munged did not come up (see /var/log/munge/munged.log)"
}

start() {
  if status; then
    say "already running (SLURM_CONF=$conf)"
    return 0
  fi
  [ "$(id -u)" -eq 0 ] || die "needs root: slurmd starts jobs as their users (not root here: uid $(id -u))"
  install
  stop_daemons quiet
  write_conf
  start_munge
  slurmctld -f "$conf" || die "slurmctld did not start (see $dir/log/slurmctld.log)"
  slurmd -f "$conf" || die "slurmd did not start (see $dir/log/slurmd.log)"
  local i
  for i in $(seq 300); do
    if status; then
      say "up: node $(hostname -s) with $(nproc) CPUs (SLURM_CONF=$conf)"
      return 0
    fi
    sleep 0.1
  done
  tail -5 "$dir/log/slurmctld.log" "$dir/log/slurmd.log" >&2 || true
  die "the node did not become idle within 30 s"
}

stop_pid() {
  local pidfile="$1" pid i
  pid="$(pid_of "$pidfile")"
  if alive "$pid"; then
    kill -TERM "$pid" 2>/dev/null || true
    for i in $(seq 100); do
      alive "$pid" || break
      sleep 0.1
    done
    alive "$pid" && kill -KILL "$pid" 2>/dev/null || true
  fi
  rm -f "$pidfile"
}

stop_daemons() {
  stop_pid "$dir/slurmd.pid"
  stop_pid "$dir/slurmctld.pid"
  stop_pid "$dir/munged.pid"
  [ "${1:-}" = quiet ] || say "stopped"
}

case "${1:-}" in
  install) install ;;
  start) start ;;
  stop) stop_daemons ;;
  status) status ;;
  env) echo "export SLURM_CONF=$conf" ;;
  *) die "usage: bash scripts/slurm.sh install|start|status|stop|env" ;;
esac
