#!/usr/bin/env bash
# Installs the system packages ellitrack builds against (OpenCV 4.6 headers and libs, and the
# clang that the opencv crate's binding generator needs), and the ffmpeg program, which writes the
# H.264 clips several times faster than OpenCV's writer (README, "Measuring"). Idempotent: does nothing when they are
# present. Debian/Ubuntu only; uses sudo when not root.
set -euo pipefail

pkgs=(libopencv-dev clang libclang-dev pkg-config ffmpeg)
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ "${#missing[@]}" -eq 0 ]; then
  exit 0
fi
if ! command -v apt-get >/dev/null 2>&1; then
  echo "ellitrack setup: missing ${missing[*]} and no apt-get here; install OpenCV 4 (dev), clang and libclang by hand" >&2
  exit 1
fi
sudo=""
if [ "$(id -u)" -ne 0 ]; then
  command -v sudo >/dev/null 2>&1 || { echo "ellitrack setup: need root or sudo to install ${missing[*]}" >&2; exit 1; }
  sudo="sudo"
fi
echo "ellitrack setup: installing ${missing[*]}" >&2
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get update -qq
$sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
