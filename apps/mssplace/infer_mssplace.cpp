// `mssplace infer --model mssplace-li | mssplace-lis | mssplace-lit | mssplace-list`: the
// published late-fusion variants (models/mssplace.hpp). Inputs: images_<cam> [B, 3, H, W],
// masks_<cam> [B, 1, H, W] (lis, list), pointclouds_lidar_coords int32 [N, 4] +
// pointclouds_lidar_feats float32 [N, 1], texts_<cam> float32 [B, 512] (lit, list; CLIP
// ViT-B/32 embeddings). Weights with prefixes image_module., semantic_module., cloud_module.,
// text_module. Output final_descriptor float32 [B, 512 | 768 | 768 | 1024].
#include <mssplace/models/cloud_infer.hpp>
#include <mssplace/models/mssplace.hpp>

#include "infer_branches.hpp"
#include "infer_registry.hpp"

namespace mssplace::cli {
namespace {

struct Parts {
  bool semantic = false, text = false;
};

sparse::SparseTensor<3, float> cloud_input(Context<float>& ctx, const io::SafeTensors& raw, InferInputs& in,
                                           index_t batch) {
  const auto coords = in.i32("pointclouds_lidar_coords", {-1, 4});
  const auto feats = in.f32("pointclouds_lidar_feats", {coords.dim(0), 1});
  const index_t b = check_cloud_batch(coords, feats);
  MSSPLACE_CHECK(b == batch, ValueError, raw.source, ": key pointclouds_lidar_coords holds ", b,
                 " clouds (batch indices 0..", b - 1, ") but the camera inputs have batch size ", batch);
  return sparse::make_sparse<3>(ctx, coords, feats);
}

template <class Model>
io::SafeTensors run(const io::SafeTensors& weights, const io::SafeTensors& inputs, Parts parts) {
  InferInputs in(inputs);
  Context<float> ctx(Mode::eval);
  NoGradGuard<float> ng(ctx);
  index_t batch = -1;
  auto images = camera_images(ctx, inputs, in, "images_", 3, batch);
  std::vector<Var<float>> masks, texts;
  if (parts.semantic) masks = camera_images(ctx, inputs, in, "masks_", 1, batch);
  auto cloud = cloud_input(ctx, inputs, in, batch);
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

template <class Model>
InferModel entry(const char* name, const char* help, Parts p) {
  return {name, help, [p](const io::SafeTensors& w, const io::SafeTensors& in) { return run<Model>(w, in, p); }};
}

RegisterInferModel li{entry<MSSPlaceLI<float>>("mssplace-li", "MSSPlace images + LiDAR (512-D)", {})};
RegisterInferModel lis{entry<MSSPlaceLIS<float>>("mssplace-lis", "MSSPlace images + semantic masks + LiDAR (768-D)",
                                                 {.semantic = true})};
RegisterInferModel lit{entry<MSSPlaceLIT<float>>("mssplace-lit", "MSSPlace images + LiDAR + CLIP-B text (768-D)",
                                                 {.text = true})};
RegisterInferModel list{entry<MSSPlaceLIST<float>>(
    "mssplace-list", "MSSPlace images + semantic masks + LiDAR + CLIP-B text (1024-D)", {.semantic = true, .text = true})};

}  // namespace
}  // namespace mssplace::cli
