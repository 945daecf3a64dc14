#pragma once
// The one table of models that `mssplace infer` runs. Each entry's run(weights,
// inputs) builds the model, loads the weights strictly (all missing/unexpected
// keys reported at once), runs it in eval mode and returns the outputs (at least
// "final_descriptor" float32 [B, D]). A new branch adds its header to this room
// (mssplace_app/infer/<branch>.hpp) and one row here.
#include <functional>
#include <mssplace/io/safetensors.hpp>
#include <string>
#include <vector>

#include "mssplace_app/infer/cloud.hpp"
#include "mssplace_app/infer/image.hpp"
#include "mssplace_app/infer/late_fusion.hpp"
#include "mssplace_app/infer/text.hpp"

namespace mssplace::cli {

struct InferModel {
  std::string name;
  std::string help;
  std::function<io::SafeTensors(const io::SafeTensors& weights, const io::SafeTensors& inputs)> run;
};

/// Every model of the infer contract, in the order `--help` lists them.
inline const std::vector<InferModel>& infer_models() {
  using W = const io::SafeTensors&;
  static const std::vector<InferModel> models{
      {"image", "MSSPlace image branch (ResNet18 + GeM, cameras summed, 256-D)",
       [](W w, W in) { return infer_image_branch<ImageModel<float>>(w, in, "images_", 3); }},
      {"semantic", "MSSPlace semantic-mask branch (1-channel ResNet18 + GeM, 256-D)",
       [](W w, W in) { return infer_image_branch<SemanticModel<float>>(w, in, "masks_", 1); }},
      {"cloud", "MinkLoc3Dv2 LiDAR branch (sparse 3-D FPN + GeM, 256-D)", infer_cloud_batch},
      {"text-clip-base", "text branch on CLIP ViT-B/32 embeddings (MLP 512-512-256)",
       [](W w, W in) { return infer_text(TextVariant::clip_base, w, in); }},
      {"text-clip-large", "text branch on CLIP ViT-L/14 embeddings (MLP 768-768-256)",
       [](W w, W in) { return infer_text(TextVariant::clip_large, w, in); }},
      {"text-tfidf", "text branch on TF-IDF+PCA embeddings (MLP 128-128-128)",
       [](W w, W in) { return infer_text(TextVariant::tfidf, w, in); }},
      {"mssplace-li", "MSSPlace images + LiDAR (512-D)",
       [](W w, W in) { return infer_late_fusion<MSSPlaceLI<float>>(w, in, {}); }},
      {"mssplace-lis", "MSSPlace images + semantic masks + LiDAR (768-D)",
       [](W w, W in) { return infer_late_fusion<MSSPlaceLIS<float>>(w, in, {.semantic = true}); }},
      {"mssplace-lit", "MSSPlace images + LiDAR + CLIP-B text (768-D)",
       [](W w, W in) { return infer_late_fusion<MSSPlaceLIT<float>>(w, in, {.text = true}); }},
      {"mssplace-list", "MSSPlace images + semantic masks + LiDAR + CLIP-B text (1024-D)",
       [](W w, W in) { return infer_late_fusion<MSSPlaceLIST<float>>(w, in, {.semantic = true, .text = true}); }},
  };
  return models;
}

/// The model names, in table order.
inline std::vector<std::string> infer_model_names() {
  std::vector<std::string> names;
  for (const auto& m : infer_models()) names.push_back(m.name);
  return names;
}

/// The entry named `name`, or nullptr.
inline const InferModel* find_infer_model(const std::string& name) {
  for (const auto& m : infer_models())
    if (m.name == name) return &m;
  return nullptr;
}

}  // namespace mssplace::cli
