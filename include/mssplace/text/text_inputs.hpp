#pragma once
// Text inputs for datasets (mssplace-reference.md §4.1): the text branch eats
// one float32 embedding per (frame, camera), stacked to texts_<cam> [B, D].
//   * precomputed embeddings, one file per (frame, camera), loaded by extension:
//       .npy          any float/int dtype, squeezed to [D] (like torch's .squeeze())
//       .safetensors  one tensor (or the key "embedding"), squeezed to [D]
//       .bin          raw little-endian float32 [D]
//     OpenPlaceRecognition ships torch .pt files; tools/convert_text_embeddings.py
//     converts them offline (to .npy per file or one .safetensors per camera folder);
//   * packed embeddings: <dir>/<cam>.safetensors with one [D] tensor per timestamp
//     key (what the converter's --pack writes), read by EmbeddingPack;
//   * raw descriptions encoded on the fly with a fitted TfidfPca (encode_texts).
// Every error names the file (IoError) or the camera and row (ValueError/ShapeError).
#include <cstring>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "mssplace/core/tensor.hpp"
#include "mssplace/io/npy.hpp"
#include "mssplace/io/safetensors.hpp"
#include "mssplace/text/tfidf_pca.hpp"

namespace mssplace::text {

namespace detail {
inline Tensor<float> squeeze_embedding(const io::TensorEntry& e, const std::string& path) {
  MSSPLACE_CHECK(e.dtype != io::DType::BOOL, IoError, path, ": text embedding has dtype BOOL");
  int non_one = 0;
  for (int i = 0; i < e.shape.rank(); ++i) non_one += e.shape[i] != 1;
  MSSPLACE_CHECK(e.numel() >= 1 && non_one <= 1, IoError, path, ": text embedding has shape ", e.shape.str(),
                 ", expected a vector [D] (extents of 1 are squeezed)");
  Tensor<float> t = e.tensor<float>();
  return t.reshape(Shape{t.numel()});
}
inline bool ends_with(const std::string& s, std::string_view suf) {
  return s.size() >= suf.size() && s.compare(s.size() - suf.size(), suf.size(), suf) == 0;
}
}  // namespace detail

/// One embedding [D] from a .npy, .safetensors or raw float32 .bin file.
inline Tensor<float> load_text_embedding(const std::string& path) {
  if (detail::ends_with(path, ".npy")) return detail::squeeze_embedding(io::load_npy(path), path);
  if (detail::ends_with(path, ".safetensors")) {
    const auto st = io::SafeTensors::load(path);
    if (st.contains("embedding")) return detail::squeeze_embedding(st.at("embedding"), path);
    MSSPLACE_CHECK(st.tensors.size() == 1, IoError, path, ": expected one tensor (or the key 'embedding'), found ",
                   st.tensors.size());
    return detail::squeeze_embedding(st.tensors.begin()->second, path);
  }
  if (detail::ends_with(path, ".bin")) {
    const std::string b = io::read_file(path);
    MSSPLACE_CHECK(!b.empty() && b.size() % 4 == 0, IoError, path, ": size ", b.size(),
                   " bytes is not a positive multiple of 4 (raw float32 embedding)");
    Tensor<float> t = Tensor<float>::empty(Shape{static_cast<index_t>(b.size() / 4)});
    std::memcpy(t.data(), b.data(), b.size());
    return t;
  }
  MSSPLACE_CHECK(!detail::ends_with(path, ".pt"), IoError, path,
                 ": torch .pt files cannot be read from C++; convert them with tools/convert_text_embeddings.py");
  fail<IoError>(path, ": unknown text embedding file type (expected .npy, .safetensors or .bin)");
}

/// Stacks per-sample embeddings [D] into [B, D]; every D must agree (and equal `dim` when > 0).
inline Tensor<float> stack_embeddings(const std::vector<Tensor<float>>& rows, index_t dim = 0,
                                      const std::string& what = "text embeddings") {
  MSSPLACE_CHECK(!rows.empty(), ShapeError, what, ": no rows to stack");
  const index_t d = rows[0].numel();
  MSSPLACE_CHECK(dim <= 0 || d == dim, ShapeError, what, ": embedding 0 has ", d, " values, expected ", dim);
  Tensor<float> out = Tensor<float>::empty(Shape{static_cast<index_t>(rows.size()), d});
  for (std::size_t i = 0; i < rows.size(); ++i) {
    MSSPLACE_CHECK(rows[i].numel() == d, ShapeError, what, ": embedding ", i, " has ", rows[i].numel(),
                   " values but embedding 0 has ", d);
    std::memcpy(out.data() + static_cast<index_t>(i) * d, rows[i].data(), static_cast<std::size_t>(d) * sizeof(float));
  }
  return out;
}

/// Loads and stacks the files of one camera for a batch: [B, D].
inline Tensor<float> load_text_embeddings(const std::vector<std::string>& paths, index_t dim = 0) {
  std::vector<Tensor<float>> rows;
  rows.reserve(paths.size());
  for (const auto& p : paths) rows.push_back(load_text_embedding(p));
  return stack_embeddings(rows, dim, paths.empty() ? "text embeddings" : paths[0]);
}

/// A camera's embeddings packed in one safetensors file, one [D] (or [1, D]) tensor per timestamp key.
class EmbeddingPack {
 public:
  EmbeddingPack() = default;
  explicit EmbeddingPack(const std::string& path) : st_(io::SafeTensors::load(path)) {
    for (const auto& [k, e] : st_.tensors) {
      Tensor<float> t = detail::squeeze_embedding(e, path + " key '" + k + "'");
      MSSPLACE_CHECK(dim_ == 0 || t.numel() == dim_, IoError, path, ": key '", k, "' has ", t.numel(),
                     " values, the others ", dim_);
      dim_ = t.numel();
    }
  }
  index_t dim() const { return dim_; }
  std::size_t size() const { return st_.tensors.size(); }
  bool contains(const std::string& ts) const { return st_.contains(ts); }
  Tensor<float> get(const std::string& ts) const {
    return detail::squeeze_embedding(st_.at(ts), st_.source + " key '" + ts + "'");
  }
  /// [B, D] for a batch of timestamps.
  Tensor<float> batch(const std::vector<std::string>& ts) const {
    std::vector<Tensor<float>> rows;
    for (const auto& t : ts) rows.push_back(get(t));
    return stack_embeddings(rows, dim_, st_.source);
  }

 private:
  io::SafeTensors st_;
  index_t dim_ = 0;
};

/// Raw descriptions (camera -> B strings, as data::Batch::texts holds them) encoded on
/// the fly: camera -> [B, K] float32. Empty descriptions and unseen words follow
/// TfidfVectorizer's rules (text/tfidf.hpp); invalid UTF-8 follows the model's Utf8Errors.
inline std::map<std::string, Tensor<float>> encode_texts(const TfidfPca& model,
                                                         const std::map<std::string, std::vector<std::string>>& texts) {
  std::map<std::string, Tensor<float>> out;
  for (const auto& [cam, docs] : texts) {
    try {
      out[cam] = model.transform_f32(docs);
    } catch (const ValueError& e) {
      fail<ValueError>("texts of camera ", cam, ": ", e.what());
    }
  }
  return out;
}

}  // namespace mssplace::text
