// Benchmarks of the smaller dense ops, forward + backward, float32, at shapes
// from MSSPlace's fusion/text heads: GELU (text MLP 512 wide), softmax and bmm
// (self-attention), layer_norm, transpose, concat, GeM forward (eval).
//   build/benchmarks/bench_dense --benchmark_filter=Softmax
// Compared with PyTorch by benchmarks/compare_torch.py (rows in benchmarks/compare/dense.py).
// smoke-filter: ^(BM_GeluFwdBwd/256/512|BM_SoftmaxFwdBwd/64/64/64|BM_BmmFwdBwd/64/64/256)$
#include <benchmark/benchmark.h>

#include "bench_main.hpp"

#include <mssplace/ops/activation.hpp>
#include <mssplace/ops/bmm.hpp>
#include <mssplace/ops/gem.hpp>
#include <mssplace/ops/layer_norm.hpp>
#include <mssplace/ops/shape.hpp>
#include <mssplace/ops/softmax.hpp>

using namespace mssplace;

namespace {

Tensor<float> randn(const Shape& s, std::uint64_t seed) {
  Rng rng(seed);
  auto t = Tensor<float>::empty(s);
  for (index_t i = 0; i < t.numel(); ++i) t[i] = static_cast<float>(rng.normal());
  return t;
}

// Runs y = f(ctx, x) then backward with a ones seed, each iteration on a fresh tape.
template <class F>
void fwd_bwd(benchmark::State& st, const Tensor<float>& x, F&& f) {
  for (auto _ : st) {
    Context<float> ctx(Mode::train);
    auto xv = ctx.input(x, true);
    auto y = f(ctx, xv);
    ctx.backward(y);
    benchmark::DoNotOptimize(xv.grad().data());
  }
}

// GELU on [N, D].
void BM_GeluFwdBwd(benchmark::State& st) {
  fwd_bwd(st, randn({st.range(0), st.range(1)}, 1), [](Context<float>&, const Var<float>& x) { return ops::gelu(x); });
}
BENCHMARK(BM_GeluFwdBwd)->Args({256, 512})->Args({64, 4096})->Unit(benchmark::kMillisecond)->UseRealTime();

// softmax over the last dim of [B, n, n].
void BM_SoftmaxFwdBwd(benchmark::State& st) {
  fwd_bwd(st, randn({st.range(0), st.range(1), st.range(2)}, 2),
          [](Context<float>&, const Var<float>& x) { return ops::softmax(x, -1); });
}
BENCHMARK(BM_SoftmaxFwdBwd)->Args({64, 64, 64})->Args({8, 256, 256})->Unit(benchmark::kMillisecond)->UseRealTime();

// bmm [B, n, d] x [B, d, n] (Q K^T), args (B, n, d).
void BM_BmmFwdBwd(benchmark::State& st) {
  const index_t B = st.range(0), n = st.range(1), d = st.range(2);
  auto k = randn({B, d, n}, 4);
  fwd_bwd(st, randn({B, n, d}, 3), [&](Context<float>& ctx, const Var<float>& q) {
    return ops::bmm(q, ctx.input(k, true));
  });
  st.counters["FLOP/s"] = benchmark::Counter(3 * 2.0 * B * n * n * d * double(st.iterations()),
                                             benchmark::Counter::kIsRate);
}
BENCHMARK(BM_BmmFwdBwd)->Args({64, 64, 256})->Args({128, 4, 256})->Unit(benchmark::kMillisecond)->UseRealTime();

// layer_norm over the last dim of [N, D].
void BM_LayerNormFwdBwd(benchmark::State& st) {
  const index_t N = st.range(0), D = st.range(1);
  auto w = randn({D}, 5), b = randn({D}, 6);
  fwd_bwd(st, randn({N, D}, 7), [&](Context<float>& ctx, const Var<float>& x) {
    return ops::layer_norm(x, ctx.input(w, true), ctx.input(b, true));
  });
}
BENCHMARK(BM_LayerNormFwdBwd)->Args({1024, 256})->Unit(benchmark::kMillisecond)->UseRealTime();

// transpose(1, 2) of [B, C, HW] (feature map to tokens).
void BM_TransposeFwdBwd(benchmark::State& st) {
  fwd_bwd(st, randn({st.range(0), st.range(1), st.range(2)}, 8),
          [](Context<float>&, const Var<float>& x) { return ops::transpose(x, 1, 2); });
}
BENCHMARK(BM_TransposeFwdBwd)->Args({8, 256, 280})->Unit(benchmark::kMillisecond)->UseRealTime();

// concat of two [B, C, HW] along dim 1.
void BM_ConcatFwdBwd(benchmark::State& st) {
  const Shape s{st.range(0), st.range(1), st.range(2)};
  auto other = randn(s, 10);
  fwd_bwd(st, randn(s, 9), [&](Context<float>& ctx, const Var<float>& x) {
    return ops::concat<float>({x, ctx.input(other, true)}, 1);
  });
}
BENCHMARK(BM_ConcatFwdBwd)->Args({8, 256, 280})->Unit(benchmark::kMillisecond)->UseRealTime();

// GeM forward only (eval, no tape), [8, C, H, W], p = 3.
void BM_GeMFwd(benchmark::State& st) {
  auto x = randn({8, st.range(0), st.range(1), st.range(2)}, 11);
  for (auto _ : st) {
    Context<float> ctx(Mode::eval);
    NoGradGuard<float> ng(ctx);
    auto y = ops::gem(ctx.input(x), ctx.input(Tensor<float>::full({1}, 3.f)));
    benchmark::DoNotOptimize(y.value().data());
  }
}
BENCHMARK(BM_GeMFwd)->Args({256, 14, 20})->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

MSSPLACE_BENCHMARK_MAIN();
