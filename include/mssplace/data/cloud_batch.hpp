#pragma once
// Batch clouds -> sparse input (reference §1.3, §5.1): every cloud of a
// PlaceBatch is quantised with the sparse engine (floor(p / q), duplicates
// merged), features are all ones, and the batch index is prepended:
//   coords [sum M_i, 4] int32 (batch, x, y, z), feats [sum M_i, 1] float32.
// Voxel size: 0.01 for Oxford / synth clouds in [-1, 1], 0.5 (metres) for NCLT.
#include <utility>
#include <vector>

#include "mssplace/data/sample.hpp"
#include "mssplace/sparse/quantize.hpp"

namespace mssplace::data {

inline std::pair<Tensor<std::int32_t>, Tensor<float>> quantize_clouds(const std::vector<Tensor<float>>& clouds,
                                                                       double voxel) {
  std::vector<sparse::QuantizedCloud<3, float>> q;
  q.reserve(clouds.size());
  for (std::size_t b = 0; b < clouds.size(); ++b) {
    const Tensor<float>& c = clouds[b];
    MSSPLACE_CHECK(c.rank() == 2 && c.dim(1) == 3, ShapeError, "quantize_clouds: cloud ", b, " has shape ",
                   c.shape().str(), ", expected [N, 3]");
    q.push_back(sparse::quantize<3>(c, Tensor<float>::full({c.dim(0), 1}, 1.0f), voxel, static_cast<int>(b)));
  }
  return sparse::collate(q);
}

inline std::pair<Tensor<std::int32_t>, Tensor<float>> quantize_clouds(const PlaceBatch& batch, double voxel) {
  return quantize_clouds(batch.clouds, voxel);
}

}  // namespace mssplace::data
