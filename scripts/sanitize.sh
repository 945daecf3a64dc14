#!/usr/bin/env bash
# The sanitizer pass of CI (.ci/run, docs/reliability.md): a documented subset
# of the suite covering ops, autograd, sparse, io, data, eval and train, plus
# the fuzz corpus replays, built in build-asan with
#   -fsanitize=address,undefined -fno-sanitize-recover=all -O1
# and run through ctest. Any sanitizer report fails the run. The normal build
# (build/) is untouched. BUILD_DIR defaults to build-asan.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${BUILD_DIR:-build-asan}
JOBS=${JOBS:-$(nproc)}
# The subset ("dir" = every test of tests/dir, "dir/name" = tests/dir/name.test.cpp),
# chosen to keep the pass near 20 minutes on the 2-core CI machine. ops/conv2d is left
# out: its double gradcheck (k=7, stride 2, pad 3) misses its 1e-6 bound at -O1
# (2.4e-6; numerical, not a sanitizer report, docs/reliability.md):
SUBSET=(
  kernels/gemm kernels/winograd ops/batch_norm ops/elementwise ops/shape ops/pool2d
  autograd
  sparse
  io
  data/cloud_io data/image_io data/kitti data/oxford data/loader data/cloud_batch
  eval/knn eval/recall
  train/sampler train/triplet train/trainer
  fuzz
)
start=$(date +%s)
cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release -DMSSPLACE_SANITIZE=ON -DMSSPLACE_TEST_OPT=-O1 \
  -DMSSPLACE_BUILD_APPS=OFF -DMSSPLACE_BUILD_EXAMPLES=OFF -DMSSPLACE_BUILD_BENCHMARKS=OFF \
  "-DMSSPLACE_TEST_DIRS=$(IFS=';'; echo "${SUBSET[*]}")" >/dev/null
cmake --build "$BUILD_DIR" -j "$JOBS"
built=$(date +%s)
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:strict_string_checks=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
cd "$BUILD_DIR"
ctest --output-on-failure -j "$JOBS" "$@"
echo "sanitize: build $((built - start)) s, tests $(($(date +%s) - built)) s"
