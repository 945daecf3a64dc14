#pragma once
// Rows [begin, end) of a collated PlaceBatch: the chunks of the multi-stage
// training step and the slice of each rank in data-parallel training. Every
// per-sample field is cut the same way (clouds, every camera's images, masks,
// texts and text embeddings, indices and UTMs).
#include <map>
#include <string>
#include <vector>

#include "mssplace/data/sample.hpp"

namespace mssplace::data {

/// Rows [begin, end) of the leading dimension of t (a copy).
template <class T>
Tensor<T> slice_rows(const Tensor<T>& t, index_t begin, index_t end) {
  MSSPLACE_CHECK(t.shape().rank() >= 1 && 0 <= begin && begin <= end && end <= t.dim(0), ShapeError, "slice_rows: rows [",
                 begin, ", ", end, ") of a tensor of shape ", t.shape().str());
  Shape s = t.shape();
  s[0] = end - begin;
  Tensor<T> out = Tensor<T>::empty(s);
  const index_t row = t.dim(0) ? t.numel() / t.dim(0) : 0;
  std::copy_n(t.data() + begin * row, (end - begin) * row, out.data());
  return out;
}

inline PlaceBatch slice_batch(const PlaceBatch& b, index_t begin, index_t end) {
  MSSPLACE_CHECK(0 <= begin && begin <= end && end <= b.size(), ShapeError, "slice_batch: rows [", begin, ", ", end,
                 ") of a batch of ", b.size());
  auto cut = [&](const auto& v) { return std::vector(v.begin() + begin, v.begin() + end); };
  PlaceBatch out;
  out.idxs = cut(b.idxs);
  if (b.utms.defined()) out.utms = slice_rows(b.utms, begin, end);
  if (!b.clouds.empty()) out.clouds = cut(b.clouds);
  for (const auto& [cam, t] : b.images) out.images[cam] = slice_rows(t, begin, end);
  for (const auto& [cam, t] : b.masks) out.masks[cam] = slice_rows(t, begin, end);
  for (const auto& [cam, t] : b.texts) out.texts[cam] = cut(t);
  for (const auto& [cam, t] : b.text_embeddings) out.text_embeddings[cam] = slice_rows(t, begin, end);
  return out;
}

}  // namespace mssplace::data
