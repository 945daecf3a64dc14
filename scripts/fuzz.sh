#!/usr/bin/env bash
# Runs every libFuzzer harness of tests/fuzz/ (docs/reliability.md) for SECONDS
# each (default 600) with AddressSanitizer + UndefinedBehaviorSanitizer.
#   scripts/fuzz.sh [SECONDS] [HARNESS...]      e.g. scripts/fuzz.sh 60 fuzz_npy
# Needs clang and libFuzzer (scripts/setup.sh installs clang and libfuzzer-14-dev).
# Each harness starts from its checked-in seeds tests/fuzz/corpus/<harness>/ and
# grows a working corpus in build-fuzz/corpus/<harness>/; a crash, leak, timeout
# or out-of-memory input is written to build-fuzz/artifacts/<harness>/ -- add it to
# tests/fuzz/corpus/<harness>/ once fixed (CI replays every corpus file). The
# summary (executions, new corpus entries, findings) goes to build-fuzz/summary.txt.
set -uo pipefail
cd "$(dirname "$0")/.."
SECONDS_EACH=${1:-600}
shift || true
OUT=${FUZZ_DIR:-build-fuzz}
CXX_FUZZ=${CXX_FUZZ:-clang++}
# The harness list (one per parser entry point, docs/reliability.md).
HARNESSES=(fuzz_safetensors fuzz_npy fuzz_csv fuzz_cloud fuzz_image fuzz_json fuzz_kitti fuzz_bevplace_pose fuzz_run_config
           fuzz_tokenizer)
if (($#)); then HARNESSES=("$@"); fi
mkdir -p "$OUT"
EIGEN_INC=$(pkg-config --cflags-only-I eigen3 2>/dev/null || echo -I/usr/include/eigen3)
FLAGS=(-std=c++20 -O1 -g -fno-omit-frame-pointer -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all
       -Iinclude -Itests ${EIGEN_INC//-I/-isystem })
summary="$OUT/summary.txt"
printf '%-18s %12s %10s %8s %s\n' harness executions exec/s corpus findings > "$summary"
status=0
for h in "${HARNESSES[@]}"; do
  src=tests/fuzz/$h.cpp
  [[ -f $src ]] || { echo "fuzz: no harness $src" >&2; status=1; continue; }
  echo "fuzz: building $h" >&2
  if ! nice -n 5 "$CXX_FUZZ" "${FLAGS[@]}" "$src" -o "$OUT/$h"; then status=1; continue; fi
  mkdir -p "$OUT/corpus/$h" "$OUT/artifacts/$h"
  seeds=tests/fuzz/corpus/$h
  echo "fuzz: running $h for ${SECONDS_EACH}s" >&2
  OMP_NUM_THREADS=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 ASAN_OPTIONS=detect_leaks=1 \
    nice -n 5 "$OUT/$h" "$OUT/corpus/$h" "$seeds" -max_total_time="$SECONDS_EACH" -timeout=10 -rss_limit_mb=2048 \
    -malloc_limit_mb=1024 -max_len=65536 $([[ -f tests/fuzz/$h.dict ]] && echo -dict=tests/fuzz/$h.dict) -print_final_stats=1 -artifact_prefix="$OUT/artifacts/$h/" \
    > "$OUT/$h.log" 2>&1
  rc=$?
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$OUT/$h.log" | grep -o '[0-9]*$' | tail -1)
  rate=$(grep -o 'stat::average_exec_per_sec: *[0-9]*' "$OUT/$h.log" | grep -o '[0-9]*$' | tail -1)
  ncorp=$(find "$OUT/corpus/$h" -type f | wc -l)
  found=$(find "$OUT/artifacts/$h" -type f | wc -l)
  what=none
  if ((rc != 0 || found > 0)); then
    status=1
    what="rc=$rc, $found artifact(s) in $OUT/artifacts/$h/: $(grep -m1 -o 'ERROR: [A-Za-z]*Sanitizer: [^ ]*\|ERROR: libFuzzer: [a-z-]*\|fuzz invariant failed.*\|runtime error: .*' "$OUT/$h.log")"
  fi
  printf '%-18s %12s %10s %8s %s\n' "$h" "${execs:-?}" "${rate:-?}" "$ncorp" "$what" >> "$summary"
done
cat "$summary"
exit $status
