#pragma once
// What the place-recognition datasets produce: one PlaceSample per CSV row,
// and PlaceBatch, the collated batch of reference §1.3 (images_<cam> [B,3,H,W],
// masks_<cam> [B,1,H,W], texts_<cam> [B,D], utms [B,2], idxs [B]). Clouds stay
// a list of float [N_i, 3] tensors: the sparse quantiser (sparse/quantize.hpp)
// turns them into the coordinates/features pair when the model needs them.
#include <map>
#include <string>
#include <vector>

#include "mssplace/core/error.hpp"
#include "mssplace/core/tensor.hpp"

namespace mssplace::data {

/// What to do with a sample whose files are missing or broken.
enum class BadSamplePolicy {
  fail,  ///< throw the error (it names the path and the problem)
  skip   ///< leave the sample out and record it in a BadSample report
};

struct BadSample {
  index_t index = -1;  ///< dataset row
  std::string path;    ///< offending file (or the CSV)
  std::string problem;
};

inline std::string format_bad_samples(const std::vector<BadSample>& bad) {
  std::string s;
  for (const auto& b : bad) s += "row " + std::to_string(b.index) + ": " + b.problem + "\n";
  return s;
}

struct PlaceSample {
  index_t index = -1;  ///< dataset row index (what the positive/negative masks are indexed by)
  std::string track;
  double northing = 0, easting = 0;
  bool in_query = true;
  Tensor<float> cloud;                                  ///< [N, 3] float (empty when clouds are off)
  std::map<std::string, Tensor<float>> images;          ///< camera -> [3, H, W] normalised RGB
  std::map<std::string, Tensor<float>> masks;           ///< camera -> [1, H, W] class id / 255
  std::map<std::string, std::string> texts;             ///< camera -> raw description
  std::map<std::string, Tensor<float>> text_embeddings; ///< camera -> [D] precomputed embedding
};

struct PlaceBatch {
  std::vector<index_t> idxs;
  Tensor<double> utms;  ///< [B, 2] (northing, easting)
  std::vector<Tensor<float>> clouds;
  std::map<std::string, Tensor<float>> images;           ///< camera -> [B, 3, H, W]
  std::map<std::string, Tensor<float>> masks;            ///< camera -> [B, 1, H, W]
  std::map<std::string, std::vector<std::string>> texts; ///< camera -> B strings
  std::map<std::string, Tensor<float>> text_embeddings;  ///< camera -> [B, D]
  index_t size() const { return static_cast<index_t>(idxs.size()); }
};

namespace detail {
inline Tensor<float> stack_same(const std::vector<const Tensor<float>*>& ts, const std::string& what) {
  const Shape s0 = ts.front()->shape();
  Shape out;
  out.push_back(static_cast<index_t>(ts.size()));
  for (index_t d : s0) out.push_back(d);
  auto t = Tensor<float>::empty(out);
  for (std::size_t i = 0; i < ts.size(); ++i) {
    MSSPLACE_CHECK(ts[i]->shape() == s0, ShapeError, "collate: ", what, " of sample ", i, " has shape ",
                   ts[i]->shape().str(), ", sample 0 has ", s0.str());
    std::copy_n(ts[i]->data(), s0.numel(), t.data() + static_cast<index_t>(i) * s0.numel());
  }
  return t;
}
}  // namespace detail

/// Stacks samples into a batch. Every sample must carry the same cameras and shapes.
inline PlaceBatch collate(const std::vector<PlaceSample>& samples) {
  PlaceBatch b;
  const index_t B = static_cast<index_t>(samples.size());
  b.utms = Tensor<double>::empty({B, 2});
  for (index_t i = 0; i < B; ++i) {
    const auto& s = samples[static_cast<std::size_t>(i)];
    b.idxs.push_back(s.index);
    b.utms[2 * i] = s.northing;
    b.utms[2 * i + 1] = s.easting;
    if (s.cloud.defined()) b.clouds.push_back(s.cloud);
  }
  if (samples.empty()) return b;
  auto stack_map = [&](auto member, std::map<std::string, Tensor<float>>& out, const char* what) {
    for (const auto& [cam, t0] : samples.front().*member) {
      (void)t0;
      std::vector<const Tensor<float>*> ts;
      for (const auto& s : samples) {
        auto it = (s.*member).find(cam);
        MSSPLACE_CHECK(it != (s.*member).end(), ValueError, "collate: sample ", s.index, " has no ", what, " for ",
                       cam);
        ts.push_back(&it->second);
      }
      out[cam] = detail::stack_same(ts, std::string(what) + " " + cam);
    }
  };
  stack_map(&PlaceSample::images, b.images, "image");
  stack_map(&PlaceSample::masks, b.masks, "mask");
  stack_map(&PlaceSample::text_embeddings, b.text_embeddings, "text embedding");
  for (const auto& [cam, t0] : samples.front().texts) {
    (void)t0;
    auto& v = b.texts[cam];
    for (const auto& s : samples) {
      auto it = s.texts.find(cam);
      MSSPLACE_CHECK(it != s.texts.end(), ValueError, "collate: sample ", s.index, " has no text for ", cam);
      v.push_back(it->second);
    }
  }
  return b;
}

}  // namespace mssplace::data
