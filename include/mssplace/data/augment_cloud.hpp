#pragma once
// Point-cloud augmentations of the train split (OpenPlaceRecognition, reference
// §8.8), seeded through an explicit Rng. Clouds are float [N, 3] (x, y, z).
// Per sample, in this order: jitter, random point removal, random translation,
// random block removal. "Removed" points are overwritten with (0, 0, 0), not
// deleted (reference §11.8), so the number of rows never changes.
// Per batch (one draw shared by every sample of the batch): rotation about z
// within +-5 degrees (row vectors right-multiplied, p' = p R) and random flips.
#include <algorithm>
#include <cmath>
#include <numeric>
#include <vector>

#include "mssplace/core/rng.hpp"
#include "mssplace/core/tensor.hpp"

namespace mssplace::data {

struct CloudAugmentOptions {
  double jitter_sigma = 0.001, jitter_clip = 0.002;
  double remove_points_max = 0.1;      ///< fraction r ~ U(0, max) of points zeroed
  double translation = 0.01;           ///< offset per axis ~ translation * N(0, 1)
  double block_probability = 0.4;      ///< RemoveRandomBlock
  double block_area_min = 0.02, block_area_max = 0.33, block_ratio_min = 0.3, block_ratio_max = 3.3;
  double rotation_degrees = 5.0;       ///< batch rotation about z
  double flip_x = 0.25, flip_y = 0.25; ///< batch flip probabilities (x first, then y)
};

namespace detail {
inline void check_cloud(const Tensor<float>& c) {
  MSSPLACE_CHECK(c.rank() == 2 && c.dim(1) == 3, ShapeError, "cloud augmentation: cloud has shape ", c.shape().str(),
                 ", expected [N, 3]");
}
}  // namespace detail

/// The four per-sample augmentations, applied in place.
inline void augment_cloud(Tensor<float>& cloud, Rng& rng, const CloudAugmentOptions& o = {}) {
  detail::check_cloud(cloud);
  const index_t n = cloud.dim(0);
  float* p = cloud.data();
  // 1. jitter: clip(N(0, sigma^2), +-clip) on every coordinate
  for (index_t i = 0; i < 3 * n; ++i)
    p[i] += static_cast<float>(std::clamp(rng.normal(0.0, o.jitter_sigma), -o.jitter_clip, o.jitter_clip));
  // 2. remove floor(N r) distinct random points (set to the origin)
  const index_t k = static_cast<index_t>(std::floor(static_cast<double>(n) * rng.uniform(0.0, o.remove_points_max)));
  if (k > 0) {
    std::vector<index_t> idx(static_cast<std::size_t>(n));
    std::iota(idx.begin(), idx.end(), index_t{0});
    for (index_t i = 0; i < k; ++i) {  // partial Fisher-Yates: k distinct indices
      const index_t j = i + static_cast<index_t>(rng.below(static_cast<std::uint64_t>(n - i)));
      std::swap(idx[static_cast<std::size_t>(i)], idx[static_cast<std::size_t>(j)]);
      float* q = p + 3 * idx[static_cast<std::size_t>(i)];
      q[0] = q[1] = q[2] = 0.0f;
    }
  }
  // 3. one Gaussian offset per axis for all points
  float t[3];
  for (float& v : t) v = static_cast<float>(o.translation * rng.normal());
  for (index_t i = 0; i < n; ++i)
    for (int a = 0; a < 3; ++a) p[3 * i + a] += t[a];
  // 4. with probability p, zero the points inside a random x-y box (strict inequalities)
  if (n > 0 && rng.bernoulli(o.block_probability)) {
    float minx = p[0], maxx = p[0], miny = p[1], maxy = p[1];
    for (index_t i = 1; i < n; ++i) {
      minx = std::min(minx, p[3 * i]);
      maxx = std::max(maxx, p[3 * i]);
      miny = std::min(miny, p[3 * i + 1]);
      maxy = std::max(maxy, p[3 * i + 1]);
    }
    const double sx = maxx - minx, sy = maxy - miny;
    const double area = rng.uniform(o.block_area_min, o.block_area_max) * sx * sy;
    const double ratio = rng.uniform(o.block_ratio_min, o.block_ratio_max);
    const double h = std::sqrt(area * ratio), w = std::sqrt(area / ratio);
    const double x0 = minx + rng.uniform() * (sx - w), y0 = miny + rng.uniform() * (sy - h);
    for (index_t i = 0; i < n; ++i) {
      float* q = p + 3 * i;
      if (q[0] > x0 && q[0] < x0 + w && q[1] > y0 && q[1] < y0 + h) q[0] = q[1] = q[2] = 0.0f;
    }
  }
}

/// One rotation and one flip drawn for the whole batch, applied to every cloud.
inline void augment_cloud_batch(std::vector<Tensor<float>>& clouds, Rng& rng, const CloudAugmentOptions& o = {}) {
  const double theta = rng.uniform(-o.rotation_degrees, o.rotation_degrees) * M_PI / 180.0;
  const double r = rng.uniform();
  const float c = static_cast<float>(std::cos(theta)), s = static_cast<float>(std::sin(theta));
  const bool fx = r <= o.flip_x, fy = !fx && r <= o.flip_x + o.flip_y;
  for (auto& cloud : clouds) {
    detail::check_cloud(cloud);
    float* p = cloud.data();
    for (index_t i = 0; i < cloud.dim(0); ++i) {
      // row vector times R_z(theta) = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
      const float x = p[3 * i], y = p[3 * i + 1];
      p[3 * i] = x * c + y * s;
      p[3 * i + 1] = -x * s + y * c;
      if (fx) p[3 * i] = -p[3 * i];
      if (fy) p[3 * i + 1] = -p[3 * i + 1];
    }
  }
}

}  // namespace mssplace::data
