// Dense-op benchmarks: SGEMM, conv2d, batch_norm, max_pool2d, GeM at ResNet18 shapes.
// Every case reports real time and a "FLOP/s" rate counter. Thread count: OMP_NUM_THREADS.
//   build/benchmarks/bench_ops --benchmark_filter=Conv2d
// Compared with PyTorch by benchmarks/compare_torch.py (rows in benchmarks/compare/ops.py).
// smoke-filter: ^(BM_Sgemm/512|BM_Conv2dFwd/256/16/20|BM_BatchNormFwdBwd/64/32/40|BM_MaxPool2dFwdBwd/64/64/80|BM_GeMFwdBwd/256/14/20)/real_time$
#include <benchmark/benchmark.h>

#include "bench_main.hpp"

#include <mssplace/ops/batch_norm.hpp>
#include <mssplace/ops/conv2d.hpp>
#include <mssplace/kernels/gemm.hpp>
#include <mssplace/ops/pool2d.hpp>
#if __has_include(<mssplace/ops/gem.hpp>)
#include <mssplace/ops/gem.hpp>
#define MSSPLACE_BENCH_GEM 1
#endif

using namespace mssplace;

namespace {

Tensor<float> randn(const Shape& s, std::uint64_t seed) {
  Rng rng(seed);
  auto t = Tensor<float>::empty(s);
  for (index_t i = 0; i < t.numel(); ++i) t[i] = static_cast<float>(rng.normal());
  return t;
}

void rate(benchmark::State& st, double flop_per_iter) {
  st.counters["FLOP/s"] = benchmark::Counter(flop_per_iter * double(st.iterations()), benchmark::Counter::kIsRate);
}

// C = A B, square n, through the compiled GEMM backend (kernels/gemm.hpp).
void BM_Sgemm(benchmark::State& st) {
  const index_t n = st.range(0);
  auto a = randn({n, n}, 1), b = randn({n, n}, 2);
  Tensor<float> c({n, n});
  for (auto _ : st) {
    kernels::gemm<float>(false, false, n, n, n, 1.f, a.data(), n, b.data(), n, 0.f, c.data(), n);
    benchmark::DoNotOptimize(c.data());
  }
  rate(st, 2.0 * double(n) * double(n) * double(n));
}
BENCHMARK(BM_Sgemm)->Arg(512)->Arg(1024)->Arg(2048)->Unit(benchmark::kMillisecond)->UseRealTime();

// The same through Eigen's GEMM (the fallback backend), for the backend choice.
void BM_SgemmEigen(benchmark::State& st) {
  const index_t n = st.range(0);
  auto a = randn({n, n}, 1), b = randn({n, n}, 2);
  Tensor<float> c({n, n});
  for (auto _ : st) {
    kernels::gemm_eigen<float>(false, false, n, n, n, 1.f, a.data(), n, b.data(), n, 0.f, c.data(), n);
    benchmark::DoNotOptimize(c.data());
  }
  rate(st, 2.0 * double(n) * double(n) * double(n));
}
BENCHMARK(BM_SgemmEigen)->Arg(512)->Arg(1024)->Arg(2048)->Unit(benchmark::kMillisecond)->UseRealTime();

// conv2d 3x3 s1 p1, C -> C, batch 8, args (C, H, W). range(3) (optional): items per
// thread for the batch split (default 1; 0 = whole-pool GEMM per item).
struct ConvCase {
  index_t c, h, w, batch = 8, k = 3;
  int stride = 1, pad = 1;
  double flop() const { return 2.0 * double(batch * c * h * w) * double(c * k * k); }
};

void conv_bench(benchmark::State& st, const ConvCase& cc, bool with_backward, int per_thread) {
  const int saved = ops::detail::conv_items_per_thread();
  ops::detail::conv_items_per_thread() = per_thread;
  auto x = randn({cc.batch, cc.c, cc.h, cc.w}, 3);
  auto w = randn({cc.c, cc.c, cc.k, cc.k}, 4);
  w.array() *= 0.05f;
  Param<float> wp;
  wp.value = w;
  wp.grad = Tensor<float>(w.shape());
  Tensor<float> seed;
  for (auto _ : st) {
    Context<float> ctx(Mode::train);
    ctx.set_grad_enabled(with_backward);
    auto xv = ctx.input(x, with_backward);
    auto wv = ctx.param(wp);
    auto y = ops::conv2d(xv, wv, nullptr, {cc.stride, cc.pad});
    if (with_backward) {
      if (!seed.defined()) seed = Tensor<float>::full(y.shape(), 1.f);
      ctx.backward(y, seed);
    }
    benchmark::DoNotOptimize(y.value().data());
  }
  ops::detail::conv_items_per_thread() = saved;
  rate(st, cc.flop() * (with_backward ? 3.0 : 1.0));
}

void BM_Conv2dFwd(benchmark::State& st) {
  conv_bench(st, {st.range(0), st.range(1), st.range(2)}, false, 1);
}
void BM_Conv2dFwdBwd(benchmark::State& st) {
  conv_bench(st, {st.range(0), st.range(1), st.range(2)}, true, 1);
}
// Alternative threading: items in turn, each GEMM on the whole pool.
void BM_Conv2dFwdBwdPoolGemm(benchmark::State& st) {
  conv_bench(st, {st.range(0), st.range(1), st.range(2)}, true, 0);
}
void BM_Conv2dFwdPoolGemm(benchmark::State& st) {
  conv_bench(st, {st.range(0), st.range(1), st.range(2)}, false, 0);
}
// The im2col + GEMM path forced (the 3x3 stride-1 default is Winograd, kernels/winograd.hpp).
void BM_Conv2dFwdBwdIm2col(benchmark::State& st) {
  ops::detail::conv_algorithm() = ops::detail::ConvAlgo::im2col;
  conv_bench(st, {st.range(0), st.range(1), st.range(2)}, true, 1);
  ops::detail::conv_algorithm() = ops::detail::ConvAlgo::automatic;
}
// 1x1 stride-1 (the lateral conv 256 -> 256): plain GEMM, no im2col.
void BM_Conv2d1x1FwdBwd(benchmark::State& st) {
  conv_bench(st, {st.range(0), st.range(1), st.range(2), 8, 1, 1, 0}, true, 1);
}
#define RESNET_SHAPES Args({64, 64, 80})->Args({128, 32, 40})->Args({256, 16, 20})
BENCHMARK(BM_Conv2dFwd)->RESNET_SHAPES->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Conv2dFwdBwd)->RESNET_SHAPES->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Conv2dFwdPoolGemm)->RESNET_SHAPES->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Conv2dFwdBwdPoolGemm)->RESNET_SHAPES->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Conv2dFwdBwdIm2col)->RESNET_SHAPES->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Conv2d1x1FwdBwd)->Args({256, 14, 20})->Unit(benchmark::kMillisecond)->UseRealTime();

// batch_norm train forward+backward, batch 8, args (C, H, W). FLOP/s counts
// about 10 flops per element (stats, normalise, two backward reductions, dx).
void BM_BatchNormFwdBwd(benchmark::State& st) {
  const index_t c = st.range(0), h = st.range(1), w = st.range(2);
  auto x = randn({8, c, h, w}, 5);
  Param<float> wp(Shape{c}), bp(Shape{c});
  wp.value.fill(1.f);
  Tensor<float> rm({c}), rv = Tensor<float>::full({c}, 1.f), seed = randn({8, c, h, w}, 6);
  for (auto _ : st) {
    Context<float> ctx(Mode::train);
    auto xv = ctx.input(x, true);
    auto y = ops::batch_norm(xv, ctx.param(wp), ctx.param(bp), rm, rv);
    ctx.backward(y, seed);
    benchmark::DoNotOptimize(xv.grad().data());
  }
  rate(st, 10.0 * double(x.numel()));
}
BENCHMARK(BM_BatchNormFwdBwd)->Args({64, 64, 80})->Args({64, 32, 40})->Unit(benchmark::kMillisecond)->UseRealTime();

// max_pool2d 3x3 s2 p1 forward+backward, batch 8 (ResNet stem: 64 @ 112x160).
void BM_MaxPool2dFwdBwd(benchmark::State& st) {
  const index_t c = st.range(0), h = st.range(1), w = st.range(2);
  auto x = randn({8, c, h, w}, 7);
  Tensor<float> seed;
  for (auto _ : st) {
    Context<float> ctx(Mode::train);
    auto xv = ctx.input(x, true);
    auto y = ops::max_pool2d(xv, {3, 2, 1});
    if (!seed.defined()) seed = Tensor<float>::full(y.shape(), 1.f);
    ctx.backward(y, seed);
    benchmark::DoNotOptimize(xv.grad().data());
  }
  rate(st, 9.0 * double(x.numel()) / 4.0);  // 9 compares per output, outputs = numel/4
}
BENCHMARK(BM_MaxPool2dFwdBwd)->Args({64, 112, 160})->Args({64, 64, 80})->Unit(benchmark::kMillisecond)->UseRealTime();

#ifdef MSSPLACE_BENCH_GEM
// GeM (p = 3) forward+backward, batch 8, args (C, H, W): layer3 output 256 @ 14x20.
void BM_GeMFwdBwd(benchmark::State& st) {
  const index_t c = st.range(0), h = st.range(1), w = st.range(2);
  auto x = randn({8, c, h, w}, 8);
  Param<float> p(Shape{1});
  p.value.fill(3.f);
  Tensor<float> seed = Tensor<float>::full({8, c}, 1.f);
  for (auto _ : st) {
    Context<float> ctx(Mode::train);
    auto xv = ctx.input(x, true);
    auto y = ops::gem(xv, ctx.param(p));
    ctx.backward(y, seed);
    benchmark::DoNotOptimize(xv.grad().data());
  }
  rate(st, 6.0 * double(x.numel()));
}
BENCHMARK(BM_GeMFwdBwd)->Args({256, 14, 20})->Unit(benchmark::kMillisecond)->UseRealTime();
#endif

}  // namespace

MSSPLACE_BENCHMARK_MAIN();
