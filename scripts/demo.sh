#!/usr/bin/env bash
# The demo command (README quick start): set up, build the mssplace tool, then
# run `mssplace demo` (synthetic world -> every branch trained -> the paper's
# ablation table). Extra arguments go to `mssplace demo` (see --help).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
BUILD_DIR=${BUILD_DIR:-build}
cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release -DMSSPLACE_BUILD_TESTS=OFF -DMSSPLACE_BUILD_BENCHMARKS=OFF \
      -DMSSPLACE_BUILD_EXAMPLES=OFF >/dev/null
cmake --build "$BUILD_DIR" -j "$(nproc)" --target mssplace_cli
exec "$BUILD_DIR/mssplace" demo "$@"
