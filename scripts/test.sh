#!/usr/bin/env bash
# The test command (README, CI): set up, configure, build and run the whole
# suite through ctest. Slow cases (doctest suite "slow") run only when
# MSSPLACE_SLOW=1. BUILD_DIR defaults to build.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
BUILD_DIR=${BUILD_DIR:-build}
JOBS=${JOBS:-$(nproc)}
cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$BUILD_DIR" -j "$JOBS"
cd "$BUILD_DIR"
ctest --output-on-failure -j "$JOBS" "$@"
