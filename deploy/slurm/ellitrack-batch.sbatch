#!/usr/bin/env bash
# One task of an `ellitrack batch` array: task I of N tracks every N-th clip of the manifest
# (in name order, from the I-th) into OUT/NAME/; tasks share OUT without clashing.
#
#   sbatch --array=0-$((N-1)) deploy/slurm/ellitrack-batch.sbatch MANIFEST OUT N [batch options…]
#   sbatch --array=3          deploy/slurm/ellitrack-batch.sbatch MANIFEST OUT N …   # re-run index 3 only
#   ellitrack batch-report OUT                                                      # merge, after all tasks
#
# N must be given: a re-submitted index sees SLURM_ARRAY_TASK_COUNT=1, so the count is never
# read from there. Re-running an index (or the whole array) redoes only its unfinished clips.
# ELLITRACK names the binary when it is not on the PATH of the compute nodes.
#
# Resources, from measured per-clip needs (/usr/bin/time -v on `track`, 2-core machine, README
# "Many clips"): one clip keeps about one core busy (decode, track, encode on three threads;
# 0.9-1.2 cores measured), and peaks at 90-115 MB without an annotated clip, 140-195 MB with an
# H.264 clip up to 640x480, 565 MB with an H.264 clip at 1920x1080. One clip at a time per task
# (--jobs 1) on 2 CPUs, with 1 GB: room for 1080p clips. For more clips per task, raise
# --cpus-per-task and --mem together and pass --jobs (one clip per 2 CPUs and 600 MB at 1080p).
# Set --time from your clips: about 0.012 s per 480x270 frame, 0.02 s at 640x480 and 0.15 s at
# 1920x1080 with an H.264 clip, times the frames per task (the manifest's frames ÷ N), plus margin.
#SBATCH --job-name=ellitrack
#SBATCH --cpus-per-task=2
#SBATCH --mem=1G
#SBATCH --output=ellitrack-%A_%a.log
set -euo pipefail
if [ "$#" -lt 3 ]; then
  echo "usage: sbatch --array=0-\$((N-1)) $0 MANIFEST OUT N [batch options…]" >&2
  exit 2
fi
manifest=$1
out=$2
shards=$3
shift 3
if [ -z "${SLURM_ARRAY_TASK_ID:-}" ]; then
  echo "not an array task: submit with sbatch --array=0-$((shards - 1))" >&2
  exit 2
fi
# exec: Slurm's SIGTERM (scancel, time limit, pre-emption) reaches ellitrack itself, which
# stops at a frame, leaves the clip for the next run, and exits 143.
exec "${ELLITRACK:-ellitrack}" batch "$manifest" --out "$out" --shards "$shards" --jobs 1 --no-progress -v "$@"
