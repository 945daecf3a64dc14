#pragma once
// Positive / negative masks from geographic positions (reference §8.3):
// positive 0 < d < 10 m (strict: self and exact duplicates excluded),
// negative d > 50 m, d = 2-D Euclidean distance of (northing, easting) in double.
#include <cmath>
#include <vector>

#include "mssplace/contracts/metric_learning.hpp"
#include "mssplace/core/error.hpp"
#include "mssplace/core/geo.hpp"
#include "mssplace/core/shape.hpp"

namespace mssplace {

struct MaskOptions {
  double positive_distance = 10.0;  ///< positives: 0 < d < this
  double negative_distance = 50.0;  ///< negatives: d > this
};

// PairMask and BatchMasks: contracts/metric_learning.hpp.
inline BatchMasks make_masks(const std::vector<Position>& pos, MaskOptions opt = {}) {
  const index_t n = static_cast<index_t>(pos.size());
  BatchMasks m;
  m.positives.n = m.negatives.n = n;
  m.positives.bits.assign(static_cast<std::size_t>(n * n), 0);
  m.negatives.bits.assign(static_cast<std::size_t>(n * n), 0);
  for (index_t i = 0; i < n; ++i) {
    MSSPLACE_CHECK(std::isfinite(pos[static_cast<std::size_t>(i)].northing) &&
                       std::isfinite(pos[static_cast<std::size_t>(i)].easting),
                   ValueError, "make_masks: position ", i, " is not finite");
    for (index_t j = 0; j < n; ++j) {
      const double d = geo_distance(pos[static_cast<std::size_t>(i)], pos[static_cast<std::size_t>(j)]);
      m.positives.bits[static_cast<std::size_t>(i * n + j)] = d > 0 && d < opt.positive_distance;
      m.negatives.bits[static_cast<std::size_t>(i * n + j)] = d > opt.negative_distance;
    }
  }
  return m;
}

}  // namespace mssplace
