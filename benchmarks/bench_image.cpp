// Image branch (MSSPlace ImageModel: ResNet18 conv1..layer3 + lateral 1x1 conv + GeM) on one
// camera batch [B, 3, H, W]: eval forward (no tape) and one training step (train-mode BN,
// forward, loss = mean(d^2) as a stand-in, backward, Adam update), as in pytorch-baseline.md §3.
// The PyTorch side of the same work is benchmarks/compare/image.py. Counter peak_rss_MiB is the
// process's peak resident set (getrusage), meaningful when one case runs per process.
// smoke-filter: ^BM_Image(EvalFwd|TrainStep)/1/64/64/real_time$
#include <benchmark/benchmark.h>

#include "bench_main.hpp"
#include <sys/resource.h>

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
}
BENCHMARK(BM_ImageTrainStep)->Args({1, 64, 64})->Args({8, 256, 320})->Unit(benchmark::kMillisecond)->UseRealTime();
}  // namespace

MSSPLACE_BENCHMARK_MAIN();
