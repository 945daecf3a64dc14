// `mssplace infer --model text-clip-base | text-clip-large | text-tfidf`: MSSPlace's text
// branch (MLP In -> In -> Out shared over cameras, summed). Inputs texts_<cam> float32
// [B, D] (D = 512 / 768 / 128, one key per camera, any camera names); output
// final_descriptor float32 [B, 256 | 256 | 128]. Weights: a TextModel state dict
// ("model.fc1.weight", ...) or a LateFusionModel one, whose text_module.* keys are used
// (the other branches' keys are then ignored).
#include <mssplace/models/text_infer.hpp>

#include "infer_inputs.hpp"
#include "infer_registry.hpp"

namespace mssplace::cli {
namespace {

io::SafeTensors run_text(TextVariant v, const io::SafeTensors& weights, const io::SafeTensors& inputs) {
  InferInputs in(inputs);
  std::vector<Tensor<float>> texts;
  const auto keys = in.cameras("texts_", "text embeddings");
  for (const auto& k : keys) texts.push_back(in.f32(k, {-1, text_variant_in(v)}));
  common_batch(inputs, keys);
  in.finish();
  const bool fused = !weights.contains("model.fc1.weight") && weights.contains("text_module.model.fc1.weight");
  io::SafeTensors out;
  out.put("final_descriptor", text_descriptors(v, weights, texts, fused ? "text_module." : "", fused));
  return out;
}

RegisterInferModel reg_base{{"text-clip-base", "text branch on CLIP ViT-B/32 embeddings (MLP 512-512-256)",
                             [](const io::SafeTensors& w, const io::SafeTensors& i) {
                               return run_text(TextVariant::clip_base, w, i);
                             }}};
RegisterInferModel reg_large{{"text-clip-large", "text branch on CLIP ViT-L/14 embeddings (MLP 768-768-256)",
                              [](const io::SafeTensors& w, const io::SafeTensors& i) {
                                return run_text(TextVariant::clip_large, w, i);
                              }}};
RegisterInferModel reg_tfidf{{"text-tfidf", "text branch on TF-IDF+PCA embeddings (MLP 128-128-128)",
                              [](const io::SafeTensors& w, const io::SafeTensors& i) {
                                return run_text(TextVariant::tfidf, w, i);
                              }}};

}  // namespace
}  // namespace mssplace::cli
