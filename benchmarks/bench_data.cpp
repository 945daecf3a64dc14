// Data pipeline throughput: samples/s of load + decode (+ augment) per modality
// on a synthetic dataset written once at start-up (the tiny world rendered with
// the small preset's sensors: 80x64 images, 16-beam LiDAR, 4096-point clouds),
// the prefetching loader over all modalities, and synth generation per preset.
//   build-g/benchmarks/bench_data                       (everything; BM_Synth/full takes minutes)
//   build-g/benchmarks/bench_data --benchmark_filter=Load
// smoke-filter: ^BM_LoadCloud$|^BM_LoadAll/4$
#include <benchmark/benchmark.h>

#include "bench_main.hpp"

#include <filesystem>
#include <mssplace/data/augment_cloud.hpp>
#include <mssplace/data/augment_image.hpp>
#include <mssplace/data/loader.hpp>
#include <mssplace/data/oxford.hpp>
#include <mssplace_app/synth/generate.hpp>

using namespace mssplace;
namespace fs = std::filesystem;

namespace {
const std::string& dataset_dir() {
  static const std::string dir = [] {
    const std::string d = (fs::temp_directory_path() / ("mssplace_bench_data_" + std::to_string(::getpid()))).string();
    fs::remove_all(d);
    auto cfg = synth::preset_config("tiny");
    const auto small = synth::preset_config("small");
    cfg.image_w = small.image_w;
    cfg.image_h = small.image_h;
    cfg.lidar_beams = small.lidar_beams;
    cfg.lidar_azimuth = small.lidar_azimuth;
    synth::generate_dataset(d, cfg, 1);
    std::atexit([] { fs::remove_all((fs::temp_directory_path() / ("mssplace_bench_data_" + std::to_string(::getpid()))).string()); });
    return d;
  }();
  return dir;
}

data::PlaceDataset open(bool clouds, bool images, bool masks, bool texts, int cams) {
  data::PlaceDatasetOptions o;
  o.subset = "train";
  o.clouds = clouds;
  o.images = images;
  o.masks = masks;
  o.texts = texts;
  o.cameras = cams == 1 ? data::camera_set("F", data::DatasetKind::oxford) : data::camera_set("A", data::DatasetKind::oxford);
  if (cams == 0) o.cameras.clear();
  return data::open_oxford(dataset_dir(), o);
}

template <class F>
void run_samples(benchmark::State& st, const data::PlaceDataset& ds, F&& f) {
  index_t i = 0;
  Rng rng(1);
  for (auto _ : st) {
    f(i % ds.size(), rng);
    ++i;
  }
  st.SetItemsProcessed(static_cast<std::int64_t>(i));
  st.counters["samples_per_s"] = benchmark::Counter(static_cast<double>(i), benchmark::Counter::kIsRate);
}
}  // namespace

static void BM_LoadCloud(benchmark::State& st) {
  const auto ds = open(true, false, false, false, 0);
  run_samples(st, ds, [&](index_t i, Rng&) { benchmark::DoNotOptimize(ds.get(i).cloud.data()); });
}
BENCHMARK(BM_LoadCloud)->Unit(benchmark::kMicrosecond);

static void BM_LoadCloudAugment(benchmark::State& st) {
  const auto ds = open(true, false, false, false, 0);
  run_samples(st, ds, [&](index_t i, Rng& rng) {
    auto s = ds.get(i);
    data::augment_cloud(s.cloud, rng);
    benchmark::DoNotOptimize(s.cloud.data());
  });
}
BENCHMARK(BM_LoadCloudAugment)->Unit(benchmark::kMicrosecond);

static void BM_LoadImage(benchmark::State& st) {
  const int cams = static_cast<int>(st.range(0));
  const auto ds = open(false, true, false, false, cams);
  run_samples(st, ds, [&](index_t i, Rng&) { benchmark::DoNotOptimize(ds.get(i).images.size()); });
}
BENCHMARK(BM_LoadImage)->Arg(1)->Arg(4)->Unit(benchmark::kMicrosecond);

static void BM_LoadImageAugment(benchmark::State& st) {
  const int cams = static_cast<int>(st.range(0));
  const auto ds = open(false, true, false, false, cams);
  run_samples(st, ds, [&](index_t i, Rng& rng) {
    for (const auto& cam : ds.options().cameras) {
      data::Image8 img = ds.load_image(i, cam);
      data::augment_image(img, rng);
      benchmark::DoNotOptimize(data::image_to_tensor(img).data());
    }
  });
}
BENCHMARK(BM_LoadImageAugment)->Arg(1)->Arg(4)->Unit(benchmark::kMicrosecond);

static void BM_LoadMask(benchmark::State& st) {
  const auto ds = open(false, false, true, false, static_cast<int>(st.range(0)));
  run_samples(st, ds, [&](index_t i, Rng&) { benchmark::DoNotOptimize(ds.get(i).masks.size()); });
}
BENCHMARK(BM_LoadMask)->Arg(4)->Unit(benchmark::kMicrosecond);

static void BM_LoadText(benchmark::State& st) {
  const auto ds = open(false, false, false, true, static_cast<int>(st.range(0)));
  run_samples(st, ds, [&](index_t i, Rng&) { benchmark::DoNotOptimize(ds.get(i).texts.size()); });
}
BENCHMARK(BM_LoadText)->Arg(4)->Unit(benchmark::kMicrosecond);

static void BM_LoadAll(benchmark::State& st) {
  const auto ds = open(true, true, true, true, static_cast<int>(st.range(0)));
  run_samples(st, ds, [&](index_t i, Rng&) { benchmark::DoNotOptimize(ds.get(i).images.size()); });
}
BENCHMARK(BM_LoadAll)->Arg(1)->Arg(4)->Unit(benchmark::kMicrosecond);

/// One pass over the train split in batches of 16 (all modalities, 4 cameras, cloud augmentation),
/// with 0 (inline), 1 or 2 background workers; the consumer does nothing, so this is the loader's ceiling.
static void BM_PrefetchLoader(benchmark::State& st) {
  const auto ds = open(true, true, true, true, 4);
  std::int64_t n = 0;
  for (auto _ : st) {
    data::LoaderOptions o;
    o.workers = static_cast<int>(st.range(0));
    o.queue = 4;
    auto loader = data::make_place_loader(ds, data::shuffled_batches(ds.size(), 16, 0), o,
                                          [](data::PlaceSample& s, Rng& rng) { data::augment_cloud(s.cloud, rng); });
    while (auto b = loader.next()) n += static_cast<std::int64_t>(b->size());
  }
  st.SetItemsProcessed(n);
  st.counters["samples_per_s"] = benchmark::Counter(static_cast<double>(n), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_PrefetchLoader)->Arg(0)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

static void BM_Synth(benchmark::State& st, const char* preset) {
  const std::string d = (fs::temp_directory_path() / ("mssplace_bench_synth_" + std::to_string(::getpid()))).string();
  fs::remove_all(d);
  const auto cfg = synth::preset_config(preset);
  synth::SynthStats s;
  for (auto _ : st) s = synth::generate_dataset(d, cfg, 1, true);
  st.counters["rows"] = static_cast<double>(s.train_rows + s.val_rows + s.test_rows);
  st.counters["MB"] = static_cast<double>(s.bytes) / 1e6;
  fs::remove_all(d);
}
BENCHMARK_CAPTURE(BM_Synth, tiny, "tiny")->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
BENCHMARK_CAPTURE(BM_Synth, small, "small")->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
BENCHMARK_CAPTURE(BM_Synth, full, "full")->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();

MSSPLACE_BENCHMARK_MAIN();
