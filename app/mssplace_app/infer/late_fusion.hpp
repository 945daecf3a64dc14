#pragma once
// `mssplace infer --model mssplace-li | mssplace-lis | mssplace-lit | mssplace-list`: the
// published late-fusion variants (models/mssplace.hpp). Inputs: images_<cam> [B, 3, H, W],
// masks_<cam> [B, 1, H, W] (lis, list), pointclouds_lidar_coords int32 [N, 4] +
// pointclouds_lidar_feats float32 [N, 1], texts_<cam> float32 [B, 512] (lit, list; CLIP
// ViT-B/32 embeddings). Weights with prefixes image_module., semantic_module., cloud_module.,
// text_module. Output final_descriptor float32 [B, 512 | 768 | 768 | 1024].
#include <mssplace/models/mssplace.hpp>
#include <type_traits>

#include "mssplace_app/infer/branches.hpp"
#include "mssplace_app/infer/cloud.hpp"

namespace mssplace::cli {

/// The branches a late-fusion variant has beside images and LiDAR.
struct LateFusionParts {
  bool semantic = false, text = false;
};

/// The LiDAR batch of a late-fusion input, checked against the cameras' batch size.
inline sparse::SparseTensor<3, float> late_fusion_cloud(Context<float>& ctx, const io::SafeTensors& raw, InferInputs& in,
                                                        index_t batch) {
  const auto coords = in.i32("pointclouds_lidar_coords", {-1, 4});
  const auto feats = in.f32("pointclouds_lidar_feats", {coords.dim(0), 1});
  const index_t b = check_cloud_batch(coords, feats);
  MSSPLACE_CHECK(b == batch, ValueError, raw.source, ": key pointclouds_lidar_coords holds ", b,
                 " clouds (batch indices 0..", b - 1, ") but the camera inputs have batch size ", batch);
  return sparse::make_sparse<3>(ctx, coords, feats);
}

/// One late-fusion Model (MSSPlaceLI, MSSPlaceLIS, MSSPlaceLIT, MSSPlaceLIST) on its batch dictionary.
template <class Model>
io::SafeTensors infer_late_fusion(const io::SafeTensors& weights, const io::SafeTensors& inputs, LateFusionParts parts) {
  InferInputs in(inputs);
  Context<float> ctx(Mode::eval);
  NoGradGuard<float> ng(ctx);
  index_t batch = -1;
  auto images = camera_images(ctx, inputs, in, "images_", 3, batch);
  std::vector<Var<float>> masks, texts;
  if (parts.semantic) masks = camera_images(ctx, inputs, in, "masks_", 1, batch);
  auto cloud = late_fusion_cloud(ctx, inputs, in, batch);
  if (parts.text) texts = camera_texts(ctx, inputs, in, 512, batch);
  in.finish();
  Rng rng(0);
  Model model(rng);
  load_weights(model, weights);
  Var<float> y;
  if constexpr (std::is_same_v<Model, MSSPlaceLI<float>>)
    y = model.forward(ctx, {images, cloud});
  else if constexpr (std::is_same_v<Model, MSSPlaceLIS<float>>)
    y = model.forward(ctx, {images, masks, cloud});
  else if constexpr (std::is_same_v<Model, MSSPlaceLIT<float>>)
    y = model.forward(ctx, {images, cloud, texts});
  else
    y = model.forward(ctx, {images, masks, cloud, texts});
  return descriptor_output(y, batch);
}

}  // namespace mssplace::cli
