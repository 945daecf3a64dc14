#pragma once
// Polar resampling of a BEV image about its centre (the sensor): rows = rings of equal
// width out to the inscribed circle, columns = sectors counter-clockwise from +x (image
// right). A rotation of the vehicle becomes a circular shift of the columns, so a CNN with
// global pooling over this image is (up to the sector step and the left/right border)
// invariant to the heading — revisits that drive a road at another heading or the other way
// match. Each (ring, sector) cell is the mean of the pixels whose centres fall in it; cells
// no pixel centre falls in (near the centre, where cells are smaller than a pixel) take the
// pixel under the cell's centre. Output: float32 [1, rings, sectors], pixel / 255.
#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <memory>
#include <mutex>
#include <numbers>
#include <vector>

#include "mssplace/core/error.hpp"
#include "mssplace/core/tensor.hpp"
#include "mssplace/data/image_io.hpp"

namespace mssplace::data {

/// Which pixels feed each polar cell, for one image size and polar grid (built once, then shared).
struct PolarMap {
  int width = 0, height = 0, rings = 0, sectors = 0;
  std::vector<int> pixel_cell;  ///< per pixel: its cell, or -1 outside the circle
  std::vector<int> count;       ///< per cell: pixels in it
  std::vector<int> fallback;    ///< per cell: the pixel under its centre (used when count == 0)

  PolarMap(int w, int h, int r, int s) : width(w), height(h), rings(r), sectors(s) {
    MSSPLACE_CHECK(w > 1 && h > 1 && r > 0 && s > 0, ValueError, "PolarMap: bad size ", w, "x", h, " -> ", r, "x", s);
    const double cx = (w - 1) / 2.0, cy = (h - 1) / 2.0, rmax = std::min(cx, cy) + 0.5;
    pixel_cell.assign(static_cast<std::size_t>(w) * h, -1);
    count.assign(static_cast<std::size_t>(r) * s, 0);
    fallback.assign(count.size(), 0);
    const double two_pi = 2 * std::numbers::pi;
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        const double dx = x - cx, dy = cy - y, rad = std::hypot(dx, dy);
        if (rad >= rmax) continue;
        double a = std::atan2(dy, dx);
        if (a < 0) a += two_pi;
        const int ri = std::min(r - 1, static_cast<int>(rad / rmax * r));
        const int si = std::min(s - 1, static_cast<int>(a / two_pi * s));
        const int cell = ri * s + si;
        pixel_cell[static_cast<std::size_t>(y) * w + x] = cell;
        ++count[static_cast<std::size_t>(cell)];
      }
    for (int ri = 0; ri < r; ++ri)
      for (int si = 0; si < s; ++si) {
        const double rad = (ri + 0.5) / r * rmax, a = (si + 0.5) / s * two_pi;
        const int x = std::clamp(static_cast<int>(std::lround(cx + rad * std::cos(a))), 0, w - 1);
        const int y = std::clamp(static_cast<int>(std::lround(cy - rad * std::sin(a))), 0, h - 1);
        fallback[static_cast<std::size_t>(ri) * s + si] = y * w + x;
      }
  }

  /// The shared map of one geometry (thread-safe).
  static const PolarMap& get(int w, int h, int r, int s) {
    static std::mutex m;
    static std::map<std::array<int, 4>, std::unique_ptr<PolarMap>> cache;
    std::lock_guard<std::mutex> lock(m);
    auto& p = cache[{w, h, r, s}];
    if (!p) p = std::make_unique<PolarMap>(w, h, r, s);
    return *p;
  }
};

/// uint8 BEV image [H, W] -> float32 [1, rings, sectors] (cell means / 255).
inline Tensor<float> bev_to_polar(const Image8& img, int rings, int sectors) {
  MSSPLACE_CHECK(img.channels == 1, ShapeError, "bev_to_polar: BEV image has ", img.channels, " channels, expected 1");
  const PolarMap& pm = PolarMap::get(img.width, img.height, rings, sectors);
  std::vector<float> sum(pm.count.size(), 0.0f);
  for (std::size_t i = 0; i < img.pixels.size(); ++i)
    if (pm.pixel_cell[i] >= 0) sum[static_cast<std::size_t>(pm.pixel_cell[i])] += img.pixels[i];
  auto t = Tensor<float>::empty({1, rings, sectors});
  for (std::size_t c = 0; c < sum.size(); ++c)
    t[static_cast<index_t>(c)] = pm.count[c] ? sum[c] / (255.0f * static_cast<float>(pm.count[c]))
                                             : img.pixels[static_cast<std::size_t>(pm.fallback[c])] / 255.0f;
  return t;
}

}  // namespace mssplace::data
