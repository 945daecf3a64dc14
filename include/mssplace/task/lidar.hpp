#pragma once
// The lidar task: MinkLoc3Dv2 on clouds quantised with the run's voxel step
// (data::quantize_clouds; 0.01 for Oxford-like [-1, 1] clouds, 0.5 m for NCLT),
// with the cloud augmentations (per cloud, then across the batch) on the train split.
#include <array>
#include <string_view>

#include "mssplace/data/augment_cloud.hpp"
#include "mssplace/data/cloud_batch.hpp"
#include "mssplace/models/minkloc3d.hpp"
#include "mssplace/sparse/sparse_tensor.hpp"
#include "mssplace/task/task.hpp"

namespace mssplace {

struct LidarTask {
  static constexpr std::string_view name = "lidar";
  static constexpr std::array<std::string_view, 1> aliases{"cloud"};
  using Model = MinkLoc3Dv2<float>;
  static constexpr index_t dim = 256;
  static constexpr index_t default_chunk = 16;  // ~105 MB of tape per sample: a step stays near 2 GB at any batch
  static constexpr FileKind files = FileKind::clouds;

  Model model;
  double voxel;
  LidarTask(const TaskSettings& s, Rng& init) : model(init), voxel(s.voxel) {}

  static void select(data::PlaceDatasetOptions& o) { o.clouds = true; }
  data::PlaceSample load(const data::PlaceDataset& ds, index_t row, Rng& rng, bool augment) const {
    data::PlaceSample s;
    s.index = row;
    s.cloud = ds.load_cloud(row);
    if (augment) data::augment_cloud(s.cloud, rng);
    return s;
  }
  void augment_batch(data::PlaceBatch& b, Rng& rng) const { data::augment_cloud_batch(b.clouds, rng); }
  /// x, y, z of a raw scan (a reflectance column dropped).
  data::PlaceSample read_file(const std::string& path, data::CloudFormat fmt) const {
    Tensor<float> c = data::read_cloud(path, fmt);
    if (data::cloud_fields(fmt) == 4) {
      Tensor<float> xyz({c.dim(0), 3});
      for (index_t k = 0; k < c.dim(0); ++k)
        for (int j = 0; j < 3; ++j) xyz.at(k, j) = c.at(k, j);
      c = xyz;
    }
    data::PlaceSample s;
    s.cloud = c;
    return s;
  }
  Var<float> forward(Context<float>& ctx, const data::PlaceBatch& b) {
    auto [coords, feats] = data::quantize_clouds(b.clouds, voxel);
    return model.forward(ctx, sparse::make_sparse<3>(ctx, coords, feats));
  }
  void run_config(io::RunConfig& r, const data::PlaceDataset&) const { r.voxel = voxel; }
};

}  // namespace mssplace
