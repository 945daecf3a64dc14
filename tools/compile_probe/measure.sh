#!/bin/bash
# Compile time and peak compiler memory of one TU that includes the umbrella header, constructs
# MSSPlaceLIST and runs the image branch (issues 15 and 18). Usage: bash tools/compile_probe/measure.sh [INCLUDE_DIR]
# Compare trees side by side: git archive REV include | tar -x -C /tmp/rev && bash ... /tmp/rev/include
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
inc=${1:-$here/../../include}
out=$(mktemp -d)
for flags in "-O3" "-O0 -g"; do
  /usr/bin/time -f "[$flags] %e s wall, %U s user, %M KB peak" \
    g++ -std=c++20 $flags -fopenmp -I"$inc" -isystem /usr/include/eigen3 "$here/umbrella_list.cpp" -o "$out/probe" -lopenblas 2>&1 | tail -1
done
"$out/probe" >/dev/null && rm -rf "$out"
