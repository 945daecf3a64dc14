// Image branch (MSSPlace ImageModel: ResNet18 conv1..layer3 + lateral 1x1 conv + GeM) on one
// camera batch [B, 3, H, W]: eval forward (no tape) and one training step (train-mode BN,
// forward, loss = mean(d^2) as a stand-in, backward, Adam update), as in pytorch-baseline.md §3.
// The PyTorch side of the same work is benchmarks/compare/image.py. Counter peak_rss_MiB is the
// process's peak resident set (getrusage), meaningful when one case runs per process.
// smoke-filter: ^BM_Image(EvalFwd|TrainStep)/1/64/64/real_time$
#include <benchmark/benchmark.h>

#include "bench_main.hpp"
#include <sys/resource.h>

#include <utility>

#include <mssplace/models/image_branch.hpp>
#include <mssplace/ops/elementwise.hpp>
#include <mssplace/optim/adam.hpp>

using namespace mssplace;

namespace {
Tensor<float> random_images(index_t b, index_t h, index_t w) {
  Rng rng(42);
  auto t = Tensor<float>::empty(Shape{b, 3, h, w});
  for (index_t i = 0; i < t.numel(); ++i) t[i] = static_cast<float>(rng.normal());
  return t;
}
/// Direct-convolution FLOPs (2 per multiply-add) of the ImageModel trunk on [b, 3, h, w]:
/// {forward, conv1's share}. A training step does forward + dW + dX of every conv except
/// conv1's dX (its input needs no gradient): 3 forward - conv1. Winograd layers do fewer
/// multiplies than this; the count is the yardstick PyTorch's and our GFLOP/s share.
/// Checked against torch forward hooks: 36.97 GFLOP forward at 8 x 256 x 320.
std::pair<double, double> image_conv_flops(index_t b, index_t h, index_t w) {
  auto out = [](index_t n, index_t k, index_t s, index_t p) { return (n + 2 * p - k) / s + 1; };
  double total = 0;
  auto conv = [&](index_t cin, index_t cout, index_t k, index_t oh, index_t ow) {
    const double f = 2.0 * double(b) * double(cout) * double(cin) * double(k * k) * double(oh * ow);
    total += f;
    return f;
  };
  index_t H = out(h, 7, 2, 3), W = out(w, 7, 2, 3);
  const double conv1 = conv(3, 64, 7, H, W);
  H = out(H, 3, 2, 1), W = out(W, 3, 2, 1);  // max pool
  for (int i = 0; i < 4; ++i) conv(64, 64, 3, H, W);  // layer1
  index_t c = 64;
  for (index_t co : {128, 256}) {  // layer2, layer3: stride-2 block with 1x1 downsample, then one block
    H = out(H, 3, 2, 1), W = out(W, 3, 2, 1);
    conv(c, co, 3, H, W), conv(co, co, 3, H, W), conv(c, co, 1, H, W);
    conv(co, co, 3, H, W), conv(co, co, 3, H, W);
    c = co;
  }
  conv(256, 256, 1, H, W);  // lateral 1x1
  return {total, conv1};
}
void flops_counter(benchmark::State& state, double flops) {
  state.counters["GFLOP"] = benchmark::Counter(flops * 1e-9 * double(state.iterations()), benchmark::Counter::kIsRate);
}
double peak_rss_mib() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return double(u.ru_maxrss) / 1024.0;
}

void BM_ImageEvalFwd(benchmark::State& state) {
  const index_t b = state.range(0), h = state.range(1), w = state.range(2);
  Rng rng(1);
  ImageModel<float> model(rng);
  const Tensor<float> x = random_images(b, h, w);
  for (auto _ : state) {
    Context<float> ctx(Mode::eval);
    NoGradGuard<float> ng(ctx);
    auto y = model.forward(ctx, ctx.input(x));
    benchmark::DoNotOptimize(y.value().data());
  }
  state.counters["img/s"] = benchmark::Counter(double(b) * state.iterations(), benchmark::Counter::kIsRate);
  state.counters["peak_rss_MiB"] = peak_rss_mib();
  flops_counter(state, image_conv_flops(b, h, w).first);
}
BENCHMARK(BM_ImageEvalFwd)->Args({1, 64, 64})->Args({8, 256, 320})->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_ImageTrainStep(benchmark::State& state) {
  const index_t b = state.range(0), h = state.range(1), w = state.range(2);
  Rng rng(1);
  ImageModel<float> model(rng);
  optim::Adam<float> adam(model, {.lr = 1e-4});
  const Tensor<float> x = random_images(b, h, w);
  Context<float> ctx(Mode::train);
  for (auto _ : state) {
    zero_grad(model);
    auto d = model.forward(ctx, ctx.input(x));
    auto loss = ops::mean_all(ops::mul(d, d));
    ctx.backward(loss);
    adam.step();
    ctx.clear();
  }
  state.counters["img/s"] = benchmark::Counter(double(b) * state.iterations(), benchmark::Counter::kIsRate);
  state.counters["peak_rss_MiB"] = peak_rss_mib();
  const auto [fwd, conv1] = image_conv_flops(b, h, w);
  flops_counter(state, 3 * fwd - conv1);
}
BENCHMARK(BM_ImageTrainStep)->Args({1, 64, 64})->Args({8, 256, 320})->Unit(benchmark::kMillisecond)->UseRealTime();
}  // namespace

MSSPLACE_BENCHMARK_MAIN();
