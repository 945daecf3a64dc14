// Micro-benchmarking a kernel with Google Benchmark: ops::conv2d alone (forward, and forward +
// backward) and a composed Conv-BN-ReLU layer block in eval mode, at shapes given as
// arguments (C, H, W; batch 8, 3x3, C -> C). Each case reports a "FLOP/s" counter (shown as
// e.g. 120G/s = 120 GFLOP/s), counting a multiply-add as 2 FLOP and backward as 2x forward.
// Built only when Google Benchmark is found. Threads: OMP_NUM_THREADS.
//   build/examples/example_bench_kernel --benchmark_filter=Conv2d --benchmark_counters_tabular=true
// smoke-filter: ^BM_(Conv2dFwd|Conv2dFwdBwd|ConvBnReluEval<32>)/32/16/20/real_time$
#include <benchmark/benchmark.h>

#include <mssplace/compose/sequential.hpp>
#include <mssplace/layers/activation.hpp>
#include <mssplace/layers/batch_norm.hpp>
#include <mssplace/layers/conv2d.hpp>
#include "mssplace_app/platform/blas_reexec.hpp"  // application layer: OpenBLAS kernel choice, programs only
#include <mssplace/ops/conv2d.hpp>

namespace ms = mssplace;

namespace {

constexpr ms::index_t batch = 8;

ms::Tensor<float> randn(const ms::Shape& s, std::uint64_t seed, float scale = 1.0f) {
  ms::Rng rng(seed);
  auto t = ms::Tensor<float>::empty(s);
  for (ms::index_t i = 0; i < t.numel(); ++i) t[i] = scale * static_cast<float>(rng.normal());
  return t;
}
/// FLOP of one 3x3 stride-1 "same" convolution C -> C on [batch, C, H, W].
double conv_flop(benchmark::State& st) {
  const double c = double(st.range(0)), hw = double(st.range(1) * st.range(2));
  return 2.0 * double(batch) * c * hw * c * 9.0;
}
void set_rate(benchmark::State& st, double flop_per_iter) {
  st.counters["FLOP/s"] = benchmark::Counter(flop_per_iter * double(st.iterations()), benchmark::Counter::kIsRate);
}

void conv(benchmark::State& st, bool backward) {
  const ms::index_t c = st.range(0), h = st.range(1), w = st.range(2);
  const auto x = randn({batch, c, h, w}, 1);
  ms::Param<float> wp;
  wp.value = randn({c, c, 3, 3}, 2, 0.05f);
  wp.grad = ms::Tensor<float>(wp.value.shape());
  ms::Tensor<float> seed;
  for (auto _ : st) {
    ms::Context<float> ctx(ms::Mode::train);  // a fresh tape per iteration, as a training step
    ctx.set_grad_enabled(backward);
    auto y = ms::ops::conv2d(ctx.input(x, backward), ctx.param(wp), nullptr, {.stride = 1, .padding = 1});
    if (backward) {
      if (!seed.defined()) seed = ms::Tensor<float>::full(y.shape(), 1.0f);
      ctx.backward(y, seed);
    }
    benchmark::DoNotOptimize(y.value().data());
  }
  set_rate(st, conv_flop(st) * (backward ? 3.0 : 1.0));
}
void BM_Conv2dFwd(benchmark::State& st) { conv(st, false); }
void BM_Conv2dFwdBwd(benchmark::State& st) { conv(st, true); }

// A layer block as a user composes it; the rate counts the convolution's FLOP only.
template <int C>
void BM_ConvBnReluEval(benchmark::State& st) {
  ms::Rng rng(3);
  ms::Sequential<ms::Conv2d<C, C>, ms::BatchNorm2d<C>, ms::ReLU<>> block(rng);
  const auto x = randn({batch, C, st.range(1), st.range(2)}, 4);
  for (auto _ : st) {
    ms::Context<float> ctx(ms::Mode::eval);
    ms::NoGradGuard<float> ng(ctx);
    auto y = block.forward(ctx, ctx.input(x));
    benchmark::DoNotOptimize(y.value().data());
  }
  set_rate(st, conv_flop(st));
}

#define SHAPES Args({32, 16, 20})->Args({64, 64, 80})->Args({128, 32, 40})->Args({256, 16, 20})
BENCHMARK(BM_Conv2dFwd)->SHAPES->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Conv2dFwdBwd)->SHAPES->Unit(benchmark::kMillisecond)->UseRealTime();
// The channel count is a template argument of the layer (checked at compile time), so each
// instantiation runs its own C; the first argument must match it.
BENCHMARK_TEMPLATE(BM_ConvBnReluEval, 32)->Args({32, 16, 20})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_TEMPLATE(BM_ConvBnReluEval, 64)->Args({64, 64, 80})->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

// BENCHMARK_MAIN, plus OpenBLAS's AVX-512 kernels on CPUs Debian's OpenBLAS does
// not know (app/mssplace_app/platform/blas_reexec.hpp: it re-executes this program once with
// OPENBLAS_CORETYPE=SkylakeX; set that variable yourself to choose otherwise).
int main(int argc, char** argv) {
  mssplace::apps::prefer_avx512_blas(argv);
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
