#pragma once
// Shared pieces of the image-based `mssplace infer` models (image, semantic and the
// mssplace-* late-fusion variants): camera inputs from the batch dictionary and one
// eval-mode run with strict weight loading. Cameras are every key with the prefix
// (images_ / masks_ / texts_ + any suffix: Oxford or NCLT names), in sorted order (the
// sum does not depend on it); each camera may have its own H x W, all share B.
#include <mssplace/autograd/context.hpp>
#include <mssplace/io/state_dict.hpp>
#include <string>
#include <vector>

#include "mssplace_app/infer/inputs.hpp"

namespace mssplace::cli {

/// One Var per camera key "<prefix><cam>" with shape [B, channels, H, W] float32.
inline std::vector<Var<float>> camera_images(Context<float>& ctx, const io::SafeTensors& raw, InferInputs& in,
                                             const std::string& prefix, index_t channels, index_t& batch) {
  std::vector<Var<float>> cams;
  const auto keys = in.cameras(prefix, prefix == "masks_" ? "float32 [B, 1, H, W] semantic masks"
                                                          : "float32 [B, 3, H, W] normalised images");
  for (const auto& k : keys) cams.push_back(ctx.input(in.f32(k, {-1, channels, -1, -1})));
  batch = common_batch(raw, keys, batch);
  MSSPLACE_CHECK(batch > 0, ValueError, raw.source, ": key ", keys[0], " has batch size 0");
  return cams;
}

/// One Var per text key "texts_<cam>" with shape [B, dim] float32.
inline std::vector<Var<float>> camera_texts(Context<float>& ctx, const io::SafeTensors& raw, InferInputs& in,
                                            index_t dim, index_t& batch) {
  std::vector<Var<float>> texts;
  const auto keys = in.cameras("texts_", "float32 [B, " + std::to_string(dim) + "] text embeddings");
  for (const auto& k : keys) texts.push_back(ctx.input(in.f32(k, {-1, dim})));
  batch = common_batch(raw, keys, batch);
  return texts;
}

/// Loads weights strictly (every missing / unexpected / mismatched key reported at once).
template <class M>
void load_weights(M& model, const io::SafeTensors& weights) {
  io::load_state_dict(model, weights);
}

/// final_descriptor [B, D] float32 as an output file.
inline io::SafeTensors descriptor_output(const Var<float>& y, index_t batch) {
  MSSPLACE_CHECK(y.shape().rank() == 2 && y.dim(0) == batch, Error, "model output has shape ", y.shape().str(),
                 ", expected [", batch, ", D]");
  io::SafeTensors out;
  out.put("final_descriptor", y.value());
  return out;
}

}  // namespace mssplace::cli
