#!/bin/bash
# Compile-time budget of a model user's translation unit (issue 18; docs/performance.md
# "Compile time"): tools/compile_probe/umbrella_list.cpp (the umbrella header, MSSPlaceLIST,
# one image-branch forward) compiled at -O0 -g and -O3, header-only and linked with
# mssplace::prebuilt, optionally beside the headers of an older revision.
# Fails when the prebuilt figures pass 1 GB of peak compiler memory or 1.5x the 15 s / 25 s
# time budgets in CPU time (the ctest case compile_budget/umbrella_list checks the same).
# Usage: bash benchmarks/compile_budget.sh [BUILD_DIR] [BASE_REV]
#   BUILD_DIR  a configured build with the mssplace_prebuilt target (default: build)
#   BASE_REV   also measure the headers of this git revision, header-only (e.g. 0850ed6)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$root/build}
base=${2:-}
probe=$root/tools/compile_probe/measure.sh
defs=(--define MSSPLACE_HAS_OPENMP=1)
grep -q 'MSSPLACE_OPENBLAS_FOUND:INTERNAL=TRUE\|MSSPLACE_OPENBLAS_LIBRARY:FILEPATH=/' "$build/CMakeCache.txt" 2>/dev/null &&
  defs+=(--define MSSPLACE_HAS_BLAS=1)
cmake --build "$build" --target mssplace_prebuilt >/dev/null
echo "g++ $(g++ -dumpfullversion), $(nproc) cores; load before each compile in brackets"
if [[ -n $base ]]; then
  tmp=$(mktemp -d)
  trap 'rm -rf "$tmp"' EXIT
  git -C "$root" archive "$base" include | tar -x -C "$tmp"
  echo "-- $base, header-only"
  bash "$probe" "${defs[@]}" "$tmp/include" || true
fi
echo "-- this tree, header-only"
bash "$probe" "${defs[@]}" || true
echo "-- this tree, linked with mssplace::prebuilt ($build/libmssplace_prebuilt.a)"
bash "$probe" "${defs[@]}" --prebuilt "$build/libmssplace_prebuilt.a" \
  --budget-mb 1000 --budget-s "-O0 -g=15" --budget-s "-O3=25" --slack 1.5
