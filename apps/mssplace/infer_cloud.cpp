// `mssplace infer --model cloud`: MinkLoc3Dv2 LiDAR branch (MSSPlace's cloud_module).
// Inputs pointclouds_lidar_coords int32 [N, 4] (batch index, x, y, z voxel coordinates)
// and pointclouds_lidar_feats float32 [N, 1]; output final_descriptor float32 [B, 256].
#include <mssplace/models/cloud_infer.hpp>

#include "infer_inputs.hpp"
#include "infer_registry.hpp"

namespace mssplace::cli {
namespace {

io::SafeTensors run(const io::SafeTensors& weights, const io::SafeTensors& inputs) {
  InferInputs in(inputs);
  const auto coords = in.i32("pointclouds_lidar_coords", {-1, 4});
  const auto feats = in.f32("pointclouds_lidar_feats", {coords.dim(0), 1});
  in.finish();
  return infer_cloud(weights, coords, feats);
}

RegisterInferModel reg{{"cloud", "MinkLoc3Dv2 LiDAR branch (sparse 3-D FPN + GeM, 256-D)", run}};

}  // namespace
}  // namespace mssplace::cli
