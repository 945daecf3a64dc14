#!/bin/bash
# 2 ranks x 1 thread against 1 rank x 1 and 2 threads on the tiny synthetic world (LiDAR, 3 steps of
# batch 16 + validation, twice each), then one step of batch 2048 per branch with the default chunk.
# Usage: bash benchmarks/mpi_scaling.sh [BUILD_DIR]   (docs/distributed.md quotes its output)
set -euo pipefail
B=$(realpath "${1:-build}")
W=$(mktemp -d); cd "$W"
M=$B/mssplace
$M synth --preset tiny --out tiny >/dev/null
A="-d tiny -m lidar --fixed-batch --batch-size 16 --epochs 1 --max-batches 3 --val-split val -q"
R=""; [ "$(id -u)" = 0 ] && R=--allow-run-as-root
epoch() { python3 -c 'import json,sys; d=json.loads(open(sys.argv[1]).readlines()[-1]); print("seconds", d.get("seconds"), "comm", d.get("comm_seconds"))' "$1/log.jsonl"; }
for k in 1 2; do
  uptime | sed 's/.*load/load/'
  $M train $A --threads 2 --chunk 8 -o s1_$k >/dev/null
  mpirun $R -np 2 --oversubscribe --bind-to none $M train $A --threads 1 -o s2_$k >/dev/null
  $M train $A --threads 2 --chunk 0 -o s0_$k >/dev/null
  $M train $A --threads 1 --chunk 8 -o t1_$k >/dev/null
  for r in s1 s2 s0 t1; do echo "$r run $k: $(epoch ${r}_$k)"; done
done
for f in '^BM_ChunkedStep/1/2048/128/' '^BM_ChunkedStep/0/2048/16/'; do
  uptime | sed 's/.*load/load/'
  OMP_NUM_THREADS=2 /usr/bin/time -f "$f: %e s wall, %M KB peak" "$B/benchmarks/bench_train" --benchmark_filter="$f" 2>&1 | grep -E "BM_|peak"
done
rm -rf "$W"
