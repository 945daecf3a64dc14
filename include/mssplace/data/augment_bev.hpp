#pragma once
// Augmentations of bird's-eye-view density images (train split only), seeded via Rng:
//   rotation about the image centre, uniform in +-rotation_deg: a BEV image turns with the
//     vehicle's heading, and revisits may drive the road at another heading (or the other way);
//   a shift of up to +-shift_px pixels in x and y (the same place seen a few metres apart);
//   point dropout: every non-zero pixel is zeroed with probability dropout (a scan's points
//     vary between visits: occlusions, moving objects, range).
// Rotation and shift are one bilinear warp, out(p) = in(R^-1 (p - c - t) + c), zero outside.
#include <algorithm>
#include <cmath>
#include <numbers>

#include "mssplace/core/rng.hpp"
#include "mssplace/data/image_io.hpp"

namespace mssplace::data {

struct BevAugmentOptions {
  double rotation_deg = 180;  ///< rotation uniform in [-rotation_deg, rotation_deg]
  double shift_px = 4;        ///< shift uniform in [-shift_px, shift_px] per axis
  double dropout = 0.1;       ///< probability of zeroing each non-zero pixel
};

/// The image rotated by `radians` (counter-clockwise on screen) about its centre, then moved by (dx, dy) pixels.
inline Image8 warp_bev(const Image8& in, double radians, double dx, double dy) {
  MSSPLACE_CHECK(in.channels == 1, ShapeError, "warp_bev: BEV image has ", in.channels, " channels, expected 1");
  Image8 out(in.width, in.height, 1);
  const double cx = (in.width - 1) / 2.0, cy = (in.height - 1) / 2.0;
  const double c = std::cos(radians), s = std::sin(radians);
  for (int y = 0; y < in.height; ++y)
    for (int x = 0; x < in.width; ++x) {
      // inverse map: undo the shift, then rotate by -radians about the centre (y axis points down)
      const double u = x - cx - dx, v = y - cy - dy;
      const double sx = c * u - s * v + cx, sy = s * u + c * v + cy;
      const int x0 = static_cast<int>(std::floor(sx)), y0 = static_cast<int>(std::floor(sy));
      const double fx = sx - x0, fy = sy - y0;
      double acc = 0;
      for (int j = 0; j < 2; ++j)
        for (int i = 0; i < 2; ++i) {
          const int xx = x0 + i, yy = y0 + j;
          if (xx < 0 || yy < 0 || xx >= in.width || yy >= in.height) continue;
          acc += (i ? fx : 1 - fx) * (j ? fy : 1 - fy) * in.at(yy, xx);
        }
      out.at(y, x) = static_cast<std::uint8_t>(std::lround(std::min(255.0, acc)));
    }
  return out;
}

/// Zeroes each non-zero pixel with probability p.
inline void drop_points(Image8& img, double p, Rng& rng) {
  if (p <= 0) return;
  for (auto& v : img.pixels)
    if (v != 0 && rng.uniform() < p) v = 0;
}

/// One random rotation + shift + point dropout (in that order).
inline void augment_bev(Image8& img, Rng& rng, const BevAugmentOptions& o = {}) {
  const double a = rng.uniform(-o.rotation_deg, o.rotation_deg) * std::numbers::pi / 180.0;
  const double dx = rng.uniform(-o.shift_px, o.shift_px), dy = rng.uniform(-o.shift_px, o.shift_px);
  if (a != 0 || dx != 0 || dy != 0) img = warp_bev(img, a, dx, dy);
  drop_points(img, o.dropout, rng);
}

}  // namespace mssplace::data
