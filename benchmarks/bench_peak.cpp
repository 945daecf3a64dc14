// The machine's single-core FMA peak, the yardstick for the GFLOP/s counters of the
// conv and image benchmarks (docs/performance.md, "How close to the FMA limit").
// Each iteration runs 12 independent chains of fused multiply-adds on 512-bit
// (avx512) or 256-bit (avx2) vectors: enough chains to hide the FMA latency on two
// pipes, so the loop is bound by FMA throughput alone. Counter GFLOP (a rate: GFLOP per second) counts a
// multiply-add as 2 flops per lane. Compiled with target attributes, so every
// x86-64 build measures both widths; a path the CPU lacks is skipped.
//   build/benchmarks/bench_peak
// smoke-filter: ^BM_FmaPeak/avx2/real_time$
#include <benchmark/benchmark.h>

#include "bench_main.hpp"

#if MSSPLACE_X86_DISPATCH
#include <immintrin.h>

using namespace mssplace;

namespace {

constexpr int kChains = 12;
constexpr long kSteps = 1 << 20;

MSSPLACE_TARGET_AVX512 [[gnu::noinline]] float fma_chains_512(float seed) {
  __m512 acc[kChains];
  const __m512 a = _mm512_set1_ps(0.999999f), b = _mm512_set1_ps(seed * 1e-7f);
  for (int c = 0; c < kChains; ++c) acc[c] = _mm512_set1_ps(seed + float(c));
  for (long s = 0; s < kSteps; ++s)
#pragma GCC unroll 12
    for (int c = 0; c < kChains; ++c) acc[c] = _mm512_fmadd_ps(acc[c], a, b);
  __m512 t = acc[0];
  for (int c = 1; c < kChains; ++c) t = _mm512_add_ps(t, acc[c]);
  return _mm512_reduce_add_ps(t);
}

MSSPLACE_TARGET_AVX2 [[gnu::noinline]] float fma_chains_256(float seed) {
  __m256 acc[kChains];
  const __m256 a = _mm256_set1_ps(0.999999f), b = _mm256_set1_ps(seed * 1e-7f);
  for (int c = 0; c < kChains; ++c) acc[c] = _mm256_set1_ps(seed + float(c));
  for (long s = 0; s < kSteps; ++s)
#pragma GCC unroll 12
    for (int c = 0; c < kChains; ++c) acc[c] = _mm256_fmadd_ps(acc[c], a, b);
  __m256 t = acc[0];
  for (int c = 1; c < kChains; ++c) t = _mm256_add_ps(t, acc[c]);
  alignas(32) float v[8];
  _mm256_store_ps(v, t);
  return v[0] + v[1] + v[2] + v[3] + v[4] + v[5] + v[6] + v[7];
}

template <int Lanes>
void BM_FmaPeak(benchmark::State& state) {
  if (cpu_isa() < (Lanes == 16 ? Isa::avx512 : Isa::avx2)) {
    state.SkipWithError("this CPU lacks the instruction set");
    return;
  }
  float seed = 1.0f;
  for (auto _ : state) {
    seed = Lanes == 16 ? fma_chains_512(seed) : fma_chains_256(seed);
    benchmark::DoNotOptimize(seed);
    seed = 1.0f + seed * 1e-30f;
  }
  const double flops = 2.0 * Lanes * kChains * double(kSteps);
  state.counters["GFLOP"] = benchmark::Counter(flops * 1e-9 * double(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_FmaPeak<16>)->Name("BM_FmaPeak/avx512")->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_FmaPeak<8>)->Name("BM_FmaPeak/avx2")->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
#endif

MSSPLACE_BENCHMARK_MAIN();
