#pragma once
// Inference entry point of the text branch (`mssplace infer --model text-clip-base |
// text-clip-large | text-tfidf`, and the text part of mssplace-lit / mssplace-list):
// strict state-dict loading of a TextModel, then eval-mode forward without a tape.
//   texts: one float32 [B, D] per camera (texts_<cam>), D = 512 / 768 / 128;
//   weights: PyTorch names "model.fc1.weight" ... under `prefix` ("" for a TextModel
//   checkpoint, "text_module." inside a LateFusionModel one).
// Returns final_descriptor float32 [B, 256] (clip variants) or [B, 128] (tfidf).
// Bad input (no camera, wrong width, different batch sizes, non-finite values)
// throws ValueError/ShapeError; weight problems throw IoError listing every key.
#include <cmath>
#include <string>
#include <vector>

#include "mssplace/io/safetensors.hpp"
#include "mssplace/io/state_dict.hpp"
#include "mssplace/models/text_model.hpp"
#include "mssplace_app/infer/inputs.hpp"

namespace mssplace {

enum class TextVariant { clip_base, clip_large, tfidf };

inline const char* text_variant_name(TextVariant v) {
  switch (v) {
    case TextVariant::clip_base: return "text-clip-base";
    case TextVariant::clip_large: return "text-clip-large";
    case TextVariant::tfidf: return "text-tfidf";
  }
  return "?";
}
inline int text_variant_in(TextVariant v) { return v == TextVariant::clip_base ? 512 : v == TextVariant::clip_large ? 768 : 128; }

namespace detail {
template <int In, int Out>
Tensor<float> run_text_model(const io::SafeTensors& weights, const io::StateDictOptions& o,
                             const std::vector<Tensor<float>>& texts) {
  Rng rng(0);
  TextModel<In, Out, float> model(rng);
  io::load_state_dict(model, weights, o);
  Context<float> ctx(Mode::eval);
  NoGradGuard<float> ng(ctx);
  std::vector<Var<float>> xs;
  for (const auto& t : texts) xs.push_back(ctx.input(t));
  return model.forward(ctx, xs).value().clone();
}
}  // namespace detail

/// Descriptors [B, Out] of the text branch for per-camera embeddings [B, D].
inline Tensor<float> text_descriptors(TextVariant v, const io::SafeTensors& weights, const std::vector<Tensor<float>>& texts,
                                      const std::string& prefix = "", bool allow_unexpected = false) {
  const int in = text_variant_in(v);
  MSSPLACE_CHECK(!texts.empty(), ValueError, text_variant_name(v), ": no texts_<camera> input");
  for (std::size_t i = 0; i < texts.size(); ++i) {
    const auto& t = texts[i];
    MSSPLACE_CHECK(t.rank() == 2 && t.dim(1) == in && t.dim(0) == texts[0].dim(0) && t.dim(0) > 0, ShapeError,
                   text_variant_name(v), ": text input ", i, " has shape ", t.shape().str(), ", expected [B, ", in,
                   "] with the batch size of the first camera");
    MSSPLACE_CHECK(t.array().allFinite(), ValueError, text_variant_name(v), ": text input ", i,
                   " contains NaN or infinity");
  }
  io::StateDictOptions o{.prefix = prefix, .allow_unexpected = allow_unexpected};
  switch (v) {
    case TextVariant::clip_base: return detail::run_text_model<512, 256>(weights, o, texts);
    case TextVariant::clip_large: return detail::run_text_model<768, 256>(weights, o, texts);
    case TextVariant::tfidf: return detail::run_text_model<128, 128>(weights, o, texts);
  }
  return {};
}

}  // namespace mssplace

namespace mssplace::cli {

/// `infer --model text-*` on the batch dictionary: texts_<cam> float32 [B, D] (one key per
/// camera). Weights: a TextModel state dict ("model.fc1.weight", ...) or a LateFusionModel
/// one, whose text_module.* keys are used (the other branches' keys are then ignored).
inline io::SafeTensors infer_text(TextVariant v, const io::SafeTensors& weights, const io::SafeTensors& inputs) {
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

}  // namespace mssplace::cli
