#!/usr/bin/env bash
# Quick start 2: installs the system packages if missing and runs the whole test suite.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
cargo test --release
