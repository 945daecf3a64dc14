#pragma once
// Quantisation of point clouds into voxel coordinates and batching
// (ME sparse_quantize + batched_coordinates, reference §5.1, §6.9, §12.3):
//   v = floor(p / q) per axis (division in the point's precision, floor toward
//   minus infinity), one row per occupied voxel (the features of its first point),
//   then the batch index prepended as column 0 and the samples concatenated.
// Bad input (NaN/Inf, empty clouds, coordinates beyond the int32 range the engine
// accepts) throws ValueError naming the sample and the row.
#include <cmath>
#include <cstdint>
#include <vector>

#include "mssplace/sparse/coordinate_map.hpp"
#include "mssplace/core/tensor.hpp"

namespace mssplace::sparse {

template <int D, class T = float>
struct QuantizedCloud {
  Tensor<std::int32_t> coords;  ///< [M, D] voxel coordinates
  Tensor<T> feats;              ///< [M, C] features of the first point of each voxel
  std::vector<index_t> source;  ///< index of that point in the input
};

/// Quantises one cloud: points [N, D], features [N, C] (N rows each), voxel size q > 0.
template <int D = 3, class T>
QuantizedCloud<D, T> quantize(const Tensor<T>& points, const Tensor<T>& feats, double voxel, int sample = 0) {
  MSSPLACE_CHECK(points.rank() == 2 && points.dim(1) == D, ShapeError, "quantize: sample ", sample,
                 ": points have shape ", points.shape().str(), ", expected [N, ", D, "]");
  MSSPLACE_CHECK(feats.rank() == 2 && feats.dim(0) == points.dim(0), ShapeError, "quantize: sample ", sample,
                 ": features have shape ", feats.shape().str(), ", expected [", points.dim(0), ", C]");
  MSSPLACE_CHECK(voxel > 0 && std::isfinite(voxel), ValueError, "quantize: voxel size ", voxel, " must be > 0");
  const index_t n = points.dim(0), C = feats.dim(1);
  MSSPLACE_CHECK(n > 0, ValueError, "quantize: sample ", sample, " is an empty point cloud");
  const T q = static_cast<T>(voxel);
  CoordinateMap<D - 1> dedup;  // key width D: the D spatial coordinates
  dedup.reserve(n);
  std::vector<index_t> source;
  std::vector<std::int32_t> key(static_cast<std::size_t>(D));
  for (index_t i = 0; i < n; ++i) {
    for (int a = 0; a < D; ++a) {
      const T p = points[i * D + a];
      MSSPLACE_CHECK(std::isfinite(p), ValueError, "quantize: sample ", sample, " point ", i, " has a non-finite coordinate (", p, ")");
      const double v = std::floor(static_cast<double>(p / q));
      MSSPLACE_CHECK(std::abs(v) < double(max_abs_coordinate), ValueError, "quantize: sample ", sample, " point ", i,
                     ": voxel coordinate ", v, " overflows the int32 range (|v| must be < 2^30)");
      key[static_cast<std::size_t>(a)] = static_cast<std::int32_t>(v);
    }
    for (index_t j = 0; j < C; ++j)
      MSSPLACE_CHECK(std::isfinite(feats[i * C + j]), ValueError, "quantize: sample ", sample, " point ", i,
                     " has a non-finite feature");
    if (dedup.insert(key.data()).second) source.push_back(i);
  }
  QuantizedCloud<D, T> out;
  const index_t m = dedup.size();
  out.coords = Tensor<std::int32_t>::empty(Shape{m, D});
  std::copy(dedup.coords(), dedup.coords() + m * D, out.coords.data());
  out.feats = Tensor<T>::empty(Shape{m, C});
  for (index_t r = 0; r < m; ++r)
    std::copy_n(feats.data() + source[static_cast<std::size_t>(r)] * C, C, out.feats.data() + r * C);
  out.source = std::move(source);
  return out;
}

/// Concatenates quantised samples with the batch index prepended: coords [sum M, D+1], feats [sum M, C].
template <int D, class T>
std::pair<Tensor<std::int32_t>, Tensor<T>> collate(const std::vector<QuantizedCloud<D, T>>& clouds) {
  MSSPLACE_CHECK(!clouds.empty(), ValueError, "collate: empty batch");
  index_t total = 0;
  const index_t C = clouds[0].feats.dim(1);
  for (std::size_t b = 0; b < clouds.size(); ++b) {
    MSSPLACE_CHECK(clouds[b].feats.dim(1) == C, ShapeError, "collate: sample ", b, " has ", clouds[b].feats.dim(1),
                   " feature channels, sample 0 has ", C);
    MSSPLACE_CHECK(clouds[b].coords.dim(0) > 0, ValueError, "collate: sample ", b, " is empty");
    total += clouds[b].coords.dim(0);
  }
  auto coords = Tensor<std::int32_t>::empty(Shape{total, D + 1});
  auto feats = Tensor<T>::empty(Shape{total, C});
  index_t r = 0;
  for (std::size_t b = 0; b < clouds.size(); ++b) {
    const auto& c = clouds[b];
    for (index_t i = 0; i < c.coords.dim(0); ++i, ++r) {
      coords[r * (D + 1)] = static_cast<std::int32_t>(b);
      std::copy_n(c.coords.data() + i * D, D, coords.data() + r * (D + 1) + 1);
      std::copy_n(c.feats.data() + i * C, C, feats.data() + r * C);
    }
  }
  return {coords, feats};
}

}  // namespace mssplace::sparse
