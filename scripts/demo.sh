#!/usr/bin/env bash
# Quick start 1: installs the system packages if missing, builds, and runs the demo on the
# embedded clip. Outputs go to ./ellitrack-demo (or the folder given as the first argument).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
cargo run --release --quiet -- demo --out "${1:-ellitrack-demo}"
