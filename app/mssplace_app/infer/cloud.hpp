#pragma once
// Inference entry point of the cloud branch (`mssplace infer --model cloud`):
// validates an OpenPlaceRecognition LiDAR batch, loads a MinkLoc3Dv2 state dict
// strictly and returns final_descriptor [B, 256].
//   coords int32 [N, 4]: batch index, x, y, z (already quantised voxel coordinates;
//                        negative values allowed), batch indices 0..B-1 without gaps;
//   feats  float32 [N, 1]: finite.
// Bad input (empty cloud, batch index out of range or a missing sample, duplicate
// voxel rows, non-finite features, coordinates beyond +-2^30) throws ValueError
// naming the sample.
#include <cmath>

#include "mssplace/io/state_dict.hpp"
#include "mssplace/models/minkloc3d.hpp"
#include "mssplace_app/infer/inputs.hpp"

namespace mssplace {

/// Checks a LiDAR batch; returns B. (Duplicates and coordinate range are checked by the
/// coordinate manager when the sparse tensor is built.)
inline int check_cloud_batch(const Tensor<std::int32_t>& coords, const Tensor<float>& feats) {
  MSSPLACE_CHECK(coords.rank() == 2 && coords.dim(1) == 4, ShapeError, "cloud: pointclouds_lidar_coords has shape ",
                 coords.shape().str(), ", expected [N, 4]");
  MSSPLACE_CHECK(feats.rank() == 2 && feats.dim(1) == 1 && feats.dim(0) == coords.dim(0), ShapeError,
                 "cloud: pointclouds_lidar_feats has shape ", feats.shape().str(), ", expected [", coords.dim(0), ", 1]");
  const index_t n = coords.dim(0);
  MSSPLACE_CHECK(n > 0, ValueError, "cloud: empty point cloud (pointclouds_lidar_coords has 0 rows)");
  std::int32_t max_b = -1;
  for (index_t r = 0; r < n; ++r) {
    const std::int32_t b = coords[r * 4];
    MSSPLACE_CHECK(b >= 0, ValueError, "cloud: row ", r, " has batch index ", b, " (must be 0..B-1)");
    max_b = std::max(max_b, b);
  }
  std::vector<index_t> count(static_cast<std::size_t>(max_b) + 1, 0);
  for (index_t r = 0; r < n; ++r) {
    const std::int32_t b = coords[r * 4];
    ++count[static_cast<std::size_t>(b)];
    MSSPLACE_CHECK(std::isfinite(feats[r]), ValueError, "cloud: sample ", b, " row ", r, " has a non-finite feature (",
                   feats[r], ")");
  }
  for (std::size_t b = 0; b < count.size(); ++b)
    MSSPLACE_CHECK(count[b] > 0, ValueError, "cloud: sample ", b, " is an empty cloud (batch indices must be 0..B-1",
                   " without gaps; the largest is ", max_b, ")");
  return max_b + 1;
}

/// Descriptors [B, 256] of a validated batch, eval mode, no tape.
inline Tensor<float> cloud_descriptors(MinkLoc3Dv2<float>& model, const Tensor<std::int32_t>& coords,
                                       const Tensor<float>& feats) {
  check_cloud_batch(coords, feats);
  Context<float> ctx(Mode::eval);
  NoGradGuard<float> ng(ctx);
  auto x = sparse::make_sparse<3>(ctx, coords, feats);
  return model.forward(ctx, x).value().clone();
}

/// The whole `infer --model cloud`: strict weight loading, then cloud_descriptors.
inline io::SafeTensors infer_cloud(const io::SafeTensors& weights, const Tensor<std::int32_t>& coords,
                                   const Tensor<float>& feats) {
  Rng rng(0);
  MinkLoc3Dv2<float> model(rng);
  io::load_state_dict(model, weights);
  io::SafeTensors out;
  out.put("final_descriptor", cloud_descriptors(model, coords, feats));
  return out;
}

}  // namespace mssplace

namespace mssplace::cli {

/// `infer --model cloud` on the batch dictionary: pointclouds_lidar_coords int32 [N, 4]
/// (batch index, x, y, z voxel coordinates) and pointclouds_lidar_feats float32 [N, 1].
inline io::SafeTensors infer_cloud_batch(const io::SafeTensors& weights, const io::SafeTensors& inputs) {
  InferInputs in(inputs);
  const auto coords = in.i32("pointclouds_lidar_coords", {-1, 4});
  const auto feats = in.f32("pointclouds_lidar_feats", {coords.dim(0), 1});
  in.finish();
  return infer_cloud(weights, coords, feats);
}

}  // namespace mssplace::cli
