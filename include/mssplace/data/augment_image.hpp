#pragma once
// Image and semantic-mask augmentations of the train split (reference §8.8,
// albumentations 1.3.1 semantics), on 8-bit HWC images, seeded via Rng.
// Images, in order: GaussNoise (p 0.2, variance U(10, 50) on the 0-255 scale),
// one blur (p 0.2: motion / median 3x3 / box 3x3, weights 0.2/0.1/0.1),
// ColorJitter (always: brightness, contrast, saturation U(0.8, 1.2), hue
// shift U(-0.1, 0.1) of a turn, in random order), CoarseDropout (p 0.5, one
// hole filled with 0). Masks: one of three dropouts (p 0.2) filled with class 0.
// Approximations (documented in docs/datasets.md): the geometric distortions
// (Optical/Grid/PiecewiseAffine) and the CLAHE/Sharpen/Emboss group are not
// applied; hole sizes are given for the 320x224 Oxford images (22-66 x 32-96
// pixels) and scaled to the actual image size, so small synthetic images get
// proportionally sized holes.
#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>

#include "mssplace/core/rng.hpp"
#include "mssplace/data/image_io.hpp"

namespace mssplace::data {

struct ImageAugmentOptions {
  double noise_p = 0.2, noise_var_min = 10, noise_var_max = 50;
  double blur_p = 0.2;
  double brightness = 0.2, contrast = 0.2, saturation = 0.2, hue = 0.1;
  double dropout_p = 0.5;
  double ref_width = 320, ref_height = 224;  ///< image size the hole sizes refer to
};

namespace detail {
inline std::uint8_t clamp8(double v) { return static_cast<std::uint8_t>(std::clamp(std::lround(v), 0L, 255L)); }

inline void fill_rect(Image8& img, int y0, int x0, int h, int w, std::uint8_t v) {
  for (int y = std::max(0, y0); y < std::min(img.height, y0 + h); ++y)
    for (int x = std::max(0, x0); x < std::min(img.width, x0 + w); ++x)
      for (int c = 0; c < img.channels; ++c) img.at(y, x, c) = v;
}
// One hole of size U[hmin, hmax] x U[wmin, wmax] (reference pixels, scaled to the image).
inline void coarse_dropout(Image8& img, Rng& rng, int holes, double hmin, double hmax, double wmin, double wmax,
                           double ref_w, double ref_h) {
  const double sy = img.height / ref_h, sx = img.width / ref_w;
  for (int k = 0; k < holes; ++k) {
    const int h = std::max(1, static_cast<int>(std::lround(rng.uniform(hmin, hmax) * sy)));
    const int w = std::max(1, static_cast<int>(std::lround(rng.uniform(wmin, wmax) * sx)));
    const int y0 = static_cast<int>(rng.below(static_cast<std::uint64_t>(std::max(1, img.height - h + 1))));
    const int x0 = static_cast<int>(rng.below(static_cast<std::uint64_t>(std::max(1, img.width - w + 1))));
    fill_rect(img, y0, x0, h, w, 0);
  }
}
template <class F>
Image8 filter3(const Image8& img, F&& f) {
  Image8 out = img;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x)
      for (int c = 0; c < img.channels; ++c) {
        std::array<std::uint8_t, 9> v{};
        int n = 0;
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const int yy = std::clamp(y + dy, 0, img.height - 1), xx = std::clamp(x + dx, 0, img.width - 1);
            v[static_cast<std::size_t>(n++)] = img.at(yy, xx, c);
          }
        out.at(y, x, c) = f(v);
      }
  return out;
}
inline void rgb_to_hsv(double r, double g, double b, double& h, double& s, double& v) {
  const double mx = std::max({r, g, b}), mn = std::min({r, g, b}), d = mx - mn;
  v = mx;
  s = mx > 0 ? d / mx : 0;
  if (d <= 0) h = 0;
  else if (mx == r) h = std::fmod((g - b) / d + 6.0, 6.0) / 6.0;
  else if (mx == g) h = ((b - r) / d + 2.0) / 6.0;
  else h = ((r - g) / d + 4.0) / 6.0;
}
inline void hsv_to_rgb(double h, double s, double v, double& r, double& g, double& b) {
  h = (h - std::floor(h)) * 6.0;
  const int i = static_cast<int>(h) % 6;
  const double f = h - std::floor(h), p = v * (1 - s), q = v * (1 - s * f), t = v * (1 - s * (1 - f));
  switch (i) {
    case 0: r = v, g = t, b = p; break;
    case 1: r = q, g = v, b = p; break;
    case 2: r = p, g = v, b = t; break;
    case 3: r = p, g = q, b = v; break;
    case 4: r = t, g = p, b = v; break;
    default: r = v, g = p, b = q; break;
  }
}
}  // namespace detail

/// Applies the image pipeline in place (RGB, 3 channels).
inline void augment_image(Image8& img, Rng& rng, const ImageAugmentOptions& o = {}) {
  MSSPLACE_CHECK(img.channels == 3, ShapeError, "augment_image: expected 3 channels, got ", img.channels);
  if (rng.bernoulli(o.noise_p)) {
    const double sigma = std::sqrt(rng.uniform(o.noise_var_min, o.noise_var_max));
    for (auto& px : img.pixels) px = detail::clamp8(px + rng.normal(0.0, sigma));
  }
  if (rng.bernoulli(o.blur_p)) {
    const double pick = rng.uniform(0.0, 0.4);  // selection weights 0.2 / 0.1 / 0.1
    if (pick < 0.2) {                           // motion blur: horizontal or vertical line, length 3..7
      const int len = 3 + 2 * static_cast<int>(rng.below(3));
      const bool horizontal = rng.bernoulli(0.5);
      Image8 out = img;
      for (int y = 0; y < img.height; ++y)
        for (int x = 0; x < img.width; ++x)
          for (int c = 0; c < 3; ++c) {
            int s = 0;
            for (int k = -len / 2; k <= len / 2; ++k) {
              const int yy = horizontal ? y : std::clamp(y + k, 0, img.height - 1);
              const int xx = horizontal ? std::clamp(x + k, 0, img.width - 1) : x;
              s += img.at(yy, xx, c);
            }
            out.at(y, x, c) = detail::clamp8(static_cast<double>(s) / len);
          }
      img = std::move(out);
    } else if (pick < 0.3) {
      img = detail::filter3(img, [](std::array<std::uint8_t, 9> v) {
        std::nth_element(v.begin(), v.begin() + 4, v.end());
        return v[4];
      });
    } else {
      img = detail::filter3(img, [](const std::array<std::uint8_t, 9>& v) {
        return detail::clamp8(std::accumulate(v.begin(), v.end(), 0.0) / 9.0);
      });
    }
  }
  // ColorJitter: the four factors in random order
  std::array<int, 4> order{0, 1, 2, 3};
  for (int i = 3; i > 0; --i) std::swap(order[static_cast<std::size_t>(i)], order[rng.below(static_cast<std::uint64_t>(i + 1))]);
  for (int op : order) {
    if (op == 0) {
      const double f = rng.uniform(1 - o.brightness, 1 + o.brightness);
      for (auto& px : img.pixels) px = detail::clamp8(px * f);
    } else if (op == 1) {
      const double f = rng.uniform(1 - o.contrast, 1 + o.contrast);
      double mean = 0;  // mean of the grey image
      for (int i = 0; i < img.width * img.height; ++i)
        mean += 0.299 * img.pixels[3 * static_cast<std::size_t>(i)] + 0.587 * img.pixels[3 * static_cast<std::size_t>(i) + 1] +
                0.114 * img.pixels[3 * static_cast<std::size_t>(i) + 2];
      mean /= std::max(1, img.width * img.height);
      for (auto& px : img.pixels) px = detail::clamp8((px - mean) * f + mean);
    } else if (op == 2) {
      const double f = rng.uniform(1 - o.saturation, 1 + o.saturation);
      for (std::size_t i = 0; i + 2 < img.pixels.size(); i += 3) {
        const double g = 0.299 * img.pixels[i] + 0.587 * img.pixels[i + 1] + 0.114 * img.pixels[i + 2];
        for (int c = 0; c < 3; ++c) img.pixels[i + static_cast<std::size_t>(c)] = detail::clamp8((img.pixels[i + static_cast<std::size_t>(c)] - g) * f + g);
      }
    } else {
      const double shift = rng.uniform(-o.hue, o.hue);
      for (std::size_t i = 0; i + 2 < img.pixels.size(); i += 3) {
        double h, s, v, r, g, b;
        detail::rgb_to_hsv(img.pixels[i] / 255.0, img.pixels[i + 1] / 255.0, img.pixels[i + 2] / 255.0, h, s, v);
        detail::hsv_to_rgb(h + shift, s, v, r, g, b);
        img.pixels[i] = detail::clamp8(r * 255), img.pixels[i + 1] = detail::clamp8(g * 255), img.pixels[i + 2] = detail::clamp8(b * 255);
      }
    }
  }
  if (rng.bernoulli(o.dropout_p)) detail::coarse_dropout(img, rng, 1, 22, 66, 32, 96, o.ref_width, o.ref_height);
}

/// Mask pipeline (1 channel of class ids): with p 0.2 one of: one large hole,
/// up to 10 small holes, or a grid dropout; holes are class 0.
inline void augment_mask(Image8& mask, Rng& rng, const ImageAugmentOptions& o = {}) {
  if (!rng.bernoulli(0.2)) return;
  const double pick = rng.uniform();
  if (pick < 1.0 / 3) {
    if (rng.bernoulli(0.5)) detail::coarse_dropout(mask, rng, 1, 22, 66, 32, 96, o.ref_width, o.ref_height);
  } else if (pick < 2.0 / 3) {
    if (rng.bernoulli(0.5))
      detail::coarse_dropout(mask, rng, 1 + static_cast<int>(rng.below(10)), 10, 30, 10, 30, o.ref_width, o.ref_height);
  } else if (rng.bernoulli(0.5)) {  // grid dropout: ratio 0.05 of each cell, unit 4..30 px
    const int unit = std::max(2, static_cast<int>(std::lround(rng.uniform(4, 30) * mask.width / o.ref_width)));
    const int hole = std::max(1, static_cast<int>(std::lround(unit * std::sqrt(0.05))));
    for (int y = 0; y < mask.height; y += unit)
      for (int x = 0; x < mask.width; x += unit) detail::fill_rect(mask, y, x, hole, hole, 0);
  }
}

}  // namespace mssplace::data
