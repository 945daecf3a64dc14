// Optimizer step cost: Adam (coupled weight decay, MSSPlace's settings) over
// T tensors of E elements each, i.e. the per-iteration overhead of the update
// itself. BM_AdamStep/1/2848577 is one tensor the size of the image branch;
// /64/44509 spreads about the same count over 64 tensors (ResNet-like).
// Compared with torch.optim.Adam by benchmarks/compare/optim.py.
// smoke-filter: ^BM_AdamStep/64/44509$
#include <benchmark/benchmark.h>

#include "bench_main.hpp"

#include <mssplace/core/rng.hpp>
#include <mssplace/optim/adam.hpp>
#include <mssplace/optim/sgd.hpp>
#include <string>
#include <vector>

namespace {

struct Params {
  std::vector<mssplace::Param<float>> ps;
  Params(int tensors, mssplace::index_t elems) {
    mssplace::Rng rng(1);
    for (int t = 0; t < tensors; ++t) {
      ps.emplace_back(mssplace::Shape{elems});
      for (mssplace::index_t i = 0; i < elems; ++i) {
        ps.back().value[i] = float(rng.uniform(-1, 1));
        ps.back().grad[i] = float(rng.uniform(-1e-2, 1e-2));
      }
    }
  }
  template <class V>
  void visit_parameters(V& v) {
    for (std::size_t i = 0; i < ps.size(); ++i) v(std::to_string(i), ps[i]);
  }
};

void BM_AdamStep(benchmark::State& state) {
  Params m(int(state.range(0)), state.range(1));
  mssplace::optim::Adam<float> adam(m, {.lr = 1e-3, .weight_decay = 1e-4});
  for (auto _ : state) {
    adam.step();
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * state.range(0) * state.range(1));
}
BENCHMARK(BM_AdamStep)->Args({1, 2848577})->Args({64, 44509})->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_SgdMomentumStep(benchmark::State& state) {
  Params m(int(state.range(0)), state.range(1));
  mssplace::optim::SGD<float> sgd(m, {.lr = 1e-3, .momentum = 0.9, .weight_decay = 1e-4});
  for (auto _ : state) {
    sgd.step();
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * state.range(0) * state.range(1));
}
BENCHMARK(BM_SgdMomentumStep)->Args({64, 44509})->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

MSSPLACE_BENCHMARK_MAIN();
