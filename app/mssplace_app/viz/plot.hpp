#pragma once
// A small line-plot renderer that writes PNG files: axes with "nice" ticks,
// grid, axis labels, title and a legend, several series in distinct colours.
// Text uses stb_easy_font (Debian libstb-dev, a built-in vector font scaled to
// pixels); PNG encoding uses stb_image_write, compiled here with internal
// linkage (STB_IMAGE_WRITE_STATIC) so the header stays header-only and cannot
// clash with another translation unit's stb implementation.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "mssplace/core/error.hpp"
#include "mssplace/io/atomic_file.hpp"

#include "mssplace/io/stb.hpp"
#include <stb/stb_easy_font.h>

namespace mssplace::viz {

struct Rgb {
  std::uint8_t r = 0, g = 0, b = 0;
};

/// An RGB8 canvas with the few drawing primitives a plot needs.
class Image {
 public:
  Image(int w, int h, Rgb bg = {255, 255, 255}) : w_(w), h_(h), px_(static_cast<std::size_t>(w) * h * 3) {
    MSSPLACE_CHECK(w > 0 && h > 0 && w <= 16384 && h <= 16384, ValueError, "Image: bad size ", w, "x", h);
    for (std::size_t i = 0; i < px_.size(); i += 3) {
      px_[i] = bg.r;
      px_[i + 1] = bg.g;
      px_[i + 2] = bg.b;
    }
  }
  int width() const { return w_; }
  int height() const { return h_; }
  const std::vector<std::uint8_t>& pixels() const { return px_; }
  Rgb at(int x, int y) const {
    const std::size_t i = (static_cast<std::size_t>(y) * w_ + x) * 3;
    return {px_[i], px_[i + 1], px_[i + 2]};
  }

  void set(int x, int y, Rgb c) {
    if (x < 0 || y < 0 || x >= w_ || y >= h_) return;
    const std::size_t i = (static_cast<std::size_t>(y) * w_ + x) * 3;
    px_[i] = c.r;
    px_[i + 1] = c.g;
    px_[i + 2] = c.b;
  }
  void fill_rect(int x0, int y0, int x1, int y1, Rgb c) {  // inclusive corners
    for (int y = std::min(y0, y1); y <= std::max(y0, y1); ++y)
      for (int x = std::min(x0, x1); x <= std::max(x0, x1); ++x) set(x, y, c);
  }
  void rect(int x0, int y0, int x1, int y1, Rgb c) {
    line(x0, y0, x1, y0, c);
    line(x1, y0, x1, y1, c);
    line(x1, y1, x0, y1, c);
    line(x0, y1, x0, y0, c);
  }
  /// Bresenham line; thickness t draws a t x t square per step.
  void line(int x0, int y0, int x1, int y1, Rgb c, int t = 1) {
    const int dx = std::abs(x1 - x0), dy = -std::abs(y1 - y0), sx = x0 < x1 ? 1 : -1, sy = y0 < y1 ? 1 : -1;
    int err = dx + dy;
    while (true) {
      const int o = (t - 1) / 2;
      for (int a = 0; a < t; ++a)
        for (int b = 0; b < t; ++b) set(x0 - o + a, y0 - o + b, c);
      if (x0 == x1 && y0 == y1) break;
      const int e2 = 2 * err;
      if (e2 >= dy) {
        err += dy;
        x0 += sx;
      }
      if (e2 <= dx) {
        err += dx;
        y0 += sy;
      }
    }
  }
  /// Text with its top-left corner at (x, y); each font unit becomes `scale` pixels.
  /// vertical: rotated 90 degrees counter-clockwise (reads bottom to top), (x, y) is its bottom-left.
  void text(int x, int y, const std::string& s, Rgb c, int scale = 2, bool vertical = false) {
    for (const auto& [qx0, qy0, qx1, qy1] : glyph_quads(s))
      for (int u = qx0 * scale; u < qx1 * scale; ++u)
        for (int v = qy0 * scale; v < qy1 * scale; ++v) vertical ? set(x + v, y - u, c) : set(x + u, y + v, c);
  }
  static int text_width(const std::string& s, int scale = 2) {
    std::string copy = s;
    return stb_easy_font_width(copy.data()) * scale;
  }
  static int text_height(int scale = 2) { return 7 * scale; }

  /// PNG bytes (stb_image_write, RGB8).
  std::string png() const {
    std::string out;
    auto sink = [](void* ctx, void* data, int size) {
      static_cast<std::string*>(ctx)->append(static_cast<const char*>(data), static_cast<std::size_t>(size));
    };
    const int ok = stbi_write_png_to_func(sink, &out, w_, h_, 3, px_.data(), w_ * 3);
    MSSPLACE_CHECK(ok != 0 && !out.empty(), IoError, "Image::png: encoding failed");
    return out;
  }
  void save_png(const std::string& path) const { io::write_file_atomic(path, png()); }

 private:
  struct Quad {
    int x0, y0, x1, y1;
  };
  static std::vector<Quad> glyph_quads(const std::string& s) {
    std::string copy = s;
    std::vector<char> buf(std::max<std::size_t>(1, s.size()) * 270 * 4);  // stb: ~270 bytes per char worst case
    const int nq = stb_easy_font_print(0, 0, copy.data(), nullptr, buf.data(), static_cast<int>(buf.size()));
    std::vector<Quad> out;
    const float* v = reinterpret_cast<const float*>(buf.data());
    for (int q = 0; q < nq; ++q) {
      const float* p = v + q * 16;  // 4 vertices x (x, y, z, rgba as float)
      out.push_back({static_cast<int>(std::lround(p[0])), static_cast<int>(std::lround(p[1])),
                     static_cast<int>(std::lround(p[8])), static_cast<int>(std::lround(p[9]))});
    }
    return out;
  }
  int w_, h_;
  std::vector<std::uint8_t> px_;
};

struct Series {
  std::string label;
  std::vector<double> x, y;
};

struct PlotOptions {
  int width = 900, height = 600;
  std::string title, x_label, y_label;
  double x_min = NAN, x_max = NAN, y_min = NAN, y_max = NAN;  ///< NaN: from the data
  bool markers = true;
};

namespace detail {
/// Tick step of 1, 2 or 5 x 10^k giving about `target` intervals.
inline double nice_step(double span, int target = 6) {
  const double raw = span / target, mag = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (raw <= m * mag) return m * mag;
  return 10 * mag;
}
inline std::string tick_label(double v, double step) {
  char buf[32];
  const int decimals = step >= 1 ? 0 : static_cast<int>(std::ceil(-std::log10(step) - 1e-9));
  std::snprintf(buf, sizeof buf, "%.*f", decimals, std::abs(v) < step * 1e-6 ? 0.0 : v);
  return buf;
}
inline const std::vector<Rgb>& palette() {
  static const std::vector<Rgb> p{{31, 119, 180}, {214, 39, 40}, {44, 160, 44}, {255, 127, 14},
                                  {148, 103, 189}, {140, 86, 75}, {227, 119, 194}, {23, 190, 207}};
  return p;
}
}  // namespace detail

/// Renders the series as a line plot.
inline Image line_plot(const std::vector<Series>& series, const PlotOptions& o = {}) {
  MSSPLACE_CHECK(!series.empty(), ValueError, "line_plot: no series");
  double x0 = o.x_min, x1 = o.x_max, y0 = o.y_min, y1 = o.y_max;
  double dx0 = INFINITY, dx1 = -INFINITY, dy0 = INFINITY, dy1 = -INFINITY;
  for (const auto& s : series) {
    MSSPLACE_CHECK(s.x.size() == s.y.size(), ValueError, "line_plot: series '", s.label, "' has ", s.x.size(),
                   " x values and ", s.y.size(), " y values");
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
      dx0 = std::min(dx0, s.x[i]);
      dx1 = std::max(dx1, s.x[i]);
      dy0 = std::min(dy0, s.y[i]);
      dy1 = std::max(dy1, s.y[i]);
    }
  }
  MSSPLACE_CHECK(std::isfinite(dx0), ValueError, "line_plot: no finite point to draw");
  if (std::isnan(x0)) x0 = dx0;
  if (std::isnan(x1)) x1 = dx1;
  if (std::isnan(y0)) y0 = dy0;
  if (std::isnan(y1)) y1 = dy1;
  if (x1 <= x0) x1 = x0 + 1;
  if (y1 <= y0) y1 = y0 + 1;
  const double ystep = detail::nice_step(y1 - y0), xstep = detail::nice_step(x1 - x0);
  if (std::isnan(o.y_min)) y0 = std::floor(y0 / ystep) * ystep;
  if (std::isnan(o.y_max)) y1 = std::ceil(y1 / ystep) * ystep;

  Image img(o.width, o.height);
  const Rgb black{0, 0, 0}, grid{225, 225, 225}, dark{80, 80, 80};
  const int L = 90, R = o.width - 25, T = o.title.empty() ? 25 : 55, B = o.height - 65;
  auto px = [&](double x) { return L + static_cast<int>(std::lround((x - x0) / (x1 - x0) * (R - L))); };
  auto py = [&](double y) { return B - static_cast<int>(std::lround((y - y0) / (y1 - y0) * (B - T))); };
  // Grid and ticks.
  for (double v = std::ceil(y0 / ystep - 1e-9) * ystep; v <= y1 + ystep * 1e-9; v += ystep) {
    const int y = py(v);
    img.line(L, y, R, y, grid);
    img.line(L - 6, y, L, y, black);
    const auto s = detail::tick_label(v, ystep);
    img.text(L - 10 - Image::text_width(s), y - Image::text_height() / 2, s, dark);
  }
  for (double v = std::ceil(x0 / xstep - 1e-9) * xstep; v <= x1 + xstep * 1e-9; v += xstep) {
    const int x = px(v);
    img.line(x, T, x, B, grid);
    img.line(x, B, x, B + 6, black);
    const auto s = detail::tick_label(v, xstep);
    img.text(x - Image::text_width(s) / 2, B + 12, s, dark);
  }
  if (const double first = std::ceil(x0 / xstep - 1e-9) * xstep; first - x0 > 0.3 * xstep) {
    const auto s = detail::tick_label(x0, xstep >= 1 ? 1 : xstep);  // label the start too (N = 1)
    img.line(px(x0), B, px(x0), B + 6, black);
    img.text(px(x0) - Image::text_width(s) / 2, B + 12, s, dark);
  }
  img.rect(L, T, R, B, black);
  if (!o.title.empty()) img.text((L + R - Image::text_width(o.title, 3)) / 2, 15, o.title, black, 3);
  if (!o.x_label.empty()) img.text((L + R - Image::text_width(o.x_label)) / 2, B + 38, o.x_label, black);
  if (!o.y_label.empty()) img.text(18, (T + B + Image::text_width(o.y_label)) / 2, o.y_label, black, 2, true);
  // Series, clipped to the frame.
  for (std::size_t k = 0; k < series.size(); ++k) {
    const Rgb c = detail::palette()[k % detail::palette().size()];
    const auto& s = series[k];
    auto clip_x = [&](int x) { return std::clamp(x, L, R); };
    auto clip_y = [&](int y) { return std::clamp(y, T, B); };
    for (std::size_t i = 0; i + 1 < s.x.size(); ++i)
      if (std::isfinite(s.y[i]) && std::isfinite(s.y[i + 1]))
        img.line(clip_x(px(s.x[i])), clip_y(py(s.y[i])), clip_x(px(s.x[i + 1])), clip_y(py(s.y[i + 1])), c, 3);
    if (o.markers)
      for (std::size_t i = 0; i < s.x.size(); ++i)
        if (std::isfinite(s.y[i])) {
          const int x = clip_x(px(s.x[i])), y = clip_y(py(s.y[i]));
          img.fill_rect(x - 3, y - 3, x + 3, y + 3, c);
        }
  }
  // Legend (bottom-right inside the frame).
  int lw = 0;
  for (const auto& s : series) lw = std::max(lw, Image::text_width(s.label));
  const int row = 22, lx1 = R - 12, lx0 = lx1 - lw - 56, ly1 = B - 12, ly0 = ly1 - row * static_cast<int>(series.size()) - 8;
  img.fill_rect(lx0, ly0, lx1, ly1, {255, 255, 255});
  img.rect(lx0, ly0, lx1, ly1, dark);
  for (std::size_t k = 0; k < series.size(); ++k) {
    const Rgb c = detail::palette()[k % detail::palette().size()];
    const int y = ly0 + 8 + row * static_cast<int>(k) + row / 2 - 2;
    img.line(lx0 + 8, y, lx0 + 40, y, c, 3);
    img.fill_rect(lx0 + 21, y - 3, lx0 + 27, y + 3, c);
    img.text(lx0 + 48, y - Image::text_height() / 2, series[k].label, black);
  }
  return img;
}

inline void save_line_plot(const std::string& path, const std::vector<Series>& series, const PlotOptions& o = {}) {
  line_plot(series, o).save_png(path);
}

}  // namespace mssplace::viz
