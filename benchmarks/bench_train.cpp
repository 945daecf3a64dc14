// One training step per MSSPlace branch (forward, batch-hard mining, triplet
// loss, backward, Adam update) at batch sizes 16 and 128, the multi-stage
// step at 16..2048 with its peak resident memory, and mining + loss
// alone, so their share of a step can be read off (target: under 2%).
// Inputs are synthetic, at the demo world's sizes: clouds of 4096 points in
// [-1, 1] quantised at 0.01, 4 cameras of 3 x 64 x 80 images / 1 x 64 x 80
// masks, 4 cameras of 128-D TF-IDF features. Places come in pairs 5 m apart,
// pairs 100 m apart, as the sampler makes them.
// smoke-filter: ^BM_MiningLoss/16$
#include <benchmark/benchmark.h>

#include "bench_main.hpp"

#include <sys/resource.h>

#include <functional>
#include <mssplace/data/batch_slice.hpp>

#include <mssplace/data/cameras.hpp>
#include <mssplace/optim/adam.hpp>
#include <mssplace/task/registry.hpp>
#include <mssplace/train/trainer.hpp>

namespace ms = mssplace;

namespace {

// The benchmarks' argument: a built-in task by its index in BuiltinTasks.
enum class Modality { lidar, image, semantic, text };
std::string modality_name(Modality m) { return ms::task_names(ms::BuiltinTasks{}, false).at(static_cast<std::size_t>(m)); }
/// f(task) with a fresh task of modality m over the four cameras of "A".
template <class F>
void with_task_of(Modality m, ms::Rng& rng, F&& f) {
  const ms::TaskSettings settings{.cameras = ms::data::camera_set("A", ms::data::DatasetKind::oxford), .voxel = 0.01};
  ms::with_task(ms::BuiltinTasks{}, modality_name(m), [&]<class Tk>(std::type_identity<Tk>) {
    Tk task(settings, rng);
    f(task);
  });
}

std::vector<ms::Position> batch_positions(int b) {
  std::vector<ms::Position> p;
  for (int i = 0; i < b; ++i) p.push_back({100.0 * (i / 2), 5.0 * (i % 2)});
  return p;
}

ms::data::PlaceBatch make_batch(Modality m, int b) {
  ms::Rng rng(7);
  ms::data::PlaceBatch pb;
  const std::vector<std::string> cams = ms::data::camera_set("A", ms::data::DatasetKind::oxford);
  for (int i = 0; i < b; ++i) pb.idxs.push_back(i);
  if (m == Modality::lidar) {
    for (int i = 0; i < b; ++i) {
      ms::Tensor<float> c({4096, 3});
      for (ms::index_t k = 0; k < c.numel(); ++k) c[k] = static_cast<float>(rng.uniform(-1, 1));
      pb.clouds.push_back(c);
    }
  } else if (m == Modality::text) {
    for (const auto& cam : cams)
      for (int i = 0; i < b; ++i) pb.texts[cam].push_back("a red building on the left and " + std::to_string(i % 7) + " trees");
  } else {
    const ms::index_t ch = m == Modality::image ? 3 : 1;
    for (const auto& cam : cams) {
      ms::Tensor<float> t({b, ch, 64, 80});
      for (ms::index_t k = 0; k < t.numel(); ++k) t[k] = static_cast<float>(rng.uniform(-1, 1));
      (m == Modality::image ? pb.images : pb.masks)[cam] = t;
    }
  }
  return pb;
}

void BM_TrainStep(benchmark::State& state) {
  const auto m = static_cast<Modality>(state.range(0));
  const int b = static_cast<int>(state.range(1));
  ms::Rng rng(1);
  with_task_of(m, rng, [&]<class Tk>(Tk& task) {
  if constexpr (std::is_same_v<Tk, ms::TextTask>) {
    std::vector<std::string> docs;
    for (int i = 0; i < 200; ++i) docs.push_back("a red building on the left and " + std::to_string(i % 7) + " trees, word" + std::to_string(i));
    task.tfidf.fit(docs, 128);
  }
  ms::optim::Adam<float> adam(task.model, {.lr = 1e-3, .weight_decay = 1e-4});
  const auto batch = make_batch(m, b);
  const auto masks = ms::make_masks(batch_positions(b));
  ms::BatchHardMiner miner;
  ms::TripletMarginLoss<> loss;
  for (auto _ : state) {
    ms::Context<float> ctx(ms::Mode::train, 1);
    adam.zero_grad();
    auto emb = task.forward(ctx, batch);
    ms::Triplets t;
    {
      ms::NoGradGuard<float> ng(ctx);
      t = miner.mine(ms::EuclideanDistance{}.matrix(emb.value()), masks);
    }
    auto r = loss(emb, t);
    if (r.loss.requires_grad()) ctx.backward(r.loss);
    adam.step();
    benchmark::DoNotOptimize(r.stats.loss);
  }
  });
  state.SetLabel(modality_name(m));
}

double peak_rss_mib() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return double(u.ru_maxrss) / 1024.0;
}

// The multi-stage step (train/multistage_step.hpp) at batch B in chunks of C
// (C = 0: the single-pass step above), with the process's peak resident memory.
// Peak RSS is per process: run one case per process (--benchmark_filter).
void BM_ChunkedStep(benchmark::State& state) {
  const auto m = static_cast<Modality>(state.range(0));
  const int b = static_cast<int>(state.range(1));
  const ms::index_t chunk = state.range(2);
  ms::Rng rng(1);
  with_task_of(m, rng, [&]<class Tk>(Tk& task) {
  ms::optim::Adam<float> adam(task.model, {.lr = 1e-3, .weight_decay = 1e-4});
  const auto batch = make_batch(m, b);
  const auto pos = batch_positions(b);
  ms::BatchHardMiner miner;
  ms::TripletMarginLoss<> loss;
  std::function<ms::Var<float>(ms::Context<float>&, const ms::data::PlaceBatch&)> fwd =
      [&](ms::Context<float>& ctx, const ms::data::PlaceBatch& pb) { return task.forward(ctx, pb); };
  std::function<ms::data::PlaceBatch(const ms::data::PlaceBatch&, ms::index_t, ms::index_t)> slice = ms::data::slice_batch;
  for (auto _ : state) {
    ms::StepStats st;
    if (chunk == 0) {
      ms::Context<float> ctx(ms::Mode::train, 1);
      adam.zero_grad();
      auto emb = task.forward(ctx, batch);
      ms::Triplets t;
      {
        ms::NoGradGuard<float> ng(ctx);
        t = miner.mine(ms::EuclideanDistance{}.matrix(emb.value()), ms::make_masks(pos));
      }
      auto r = loss(emb, t);
      if (r.loss.requires_grad()) ctx.backward(r.loss);
      st.loss = r.stats.loss;
    } else {
      st = ms::multistage_step<float>(task.model, batch, pos, fwd, slice, miner, loss, 1, {.chunk = chunk});
    }
    adam.step();
    benchmark::DoNotOptimize(st.loss);
  }
  });
  state.counters["peak_rss_MiB"] = peak_rss_mib();
  state.SetLabel(modality_name(m));
}

// Mining + loss (forward and backward) on [B, 256] descriptors.
void BM_MiningLoss(benchmark::State& state) {
  const int b = static_cast<int>(state.range(0));
  ms::Rng rng(3);
  ms::Tensor<float> x({b, 256});
  for (ms::index_t k = 0; k < x.numel(); ++k) x[k] = static_cast<float>(rng.normal());
  const auto masks = ms::make_masks(batch_positions(b));
  ms::BatchHardMiner miner;
  ms::TripletMarginLoss<> loss;
  // One Context, cleared each step: constructing one (it seeds an mt19937_64)
  // belongs to the training step (BM_TrainStep), not to mining + loss.
  ms::Context<float> ctx(ms::Mode::train);
  for (auto _ : state) {
    ctx.clear();
    auto emb = ctx.input(x, true);
    auto t = miner.mine(ms::EuclideanDistance{}.matrix(x), masks);
    auto r = loss(emb, t);
    ctx.backward(r.loss);
    benchmark::DoNotOptimize(emb.grad().data());
  }
}

}  // namespace

BENCHMARK(BM_TrainStep)
    ->ArgsProduct({{static_cast<long>(Modality::lidar), static_cast<long>(Modality::image),
                    static_cast<long>(Modality::semantic), static_cast<long>(Modality::text)},
                   {16, 128}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MinTime(0.5);
// lidar and image at batch 16 / 128 / 512 / 2048, single pass (chunk 0) and in chunks; one case per process.
// Single passes only where they fit this 24 GiB machine (docs/distributed.md, memory model: ~105 MB of tape per
// LiDAR sample, ~14 MB per image sample): LiDAR up to 128, image up to 1024.
void chunked_cases(benchmark::internal::Benchmark* b) {
  const long lidar = static_cast<long>(Modality::lidar), image = static_cast<long>(Modality::image);
  for (long batch : {16, 128, 512, 2048}) {
    for (long chunk : {0, 8, 16, 32})
      if (chunk > 0 || batch <= 128) b->Args({lidar, batch, chunk});
    for (long chunk : {0, 8, 16, 128})
      if (chunk > 0 || batch <= 1024) b->Args({image, batch, chunk});
  }
  b->Args({image, 1024, 0});
  b->Args({image, 1024, 128});
}
BENCHMARK(BM_ChunkedStep)->Apply(chunked_cases)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);
BENCHMARK(BM_MiningLoss)->Arg(16)->Arg(128)->Unit(benchmark::kMicrosecond)->UseRealTime();

MSSPLACE_BENCHMARK_MAIN();
