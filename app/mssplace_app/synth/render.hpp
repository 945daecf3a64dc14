#pragma once
// Sensors of the synthetic vehicle, all by ray casting the track's scene:
//  - render_lidar: a spinning multi-beam LiDAR (beams evenly from -20 to +30
//    degrees, `azimuth` steps per turn, 1.9 m above ground), range noise and
//    dropped returns; ground returns removed; points in the vehicle frame
//    (x forward, y left, z up) cropped to |x|,|y| <= crop; resampled to
//    `points` and normalised to [-1, 1] like PointNetVLAD (zero mean, scaled).
//  - render_camera: a pinhole camera (front/rear 70 degrees, left/right 90
//    degrees horizontal field of view, 1.7 m high) giving an RGB image with the
//    track's light, colour cast, haze and noise, the semantic mask (class ids)
//    and per-entity visibility for the text generator.
#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <vector>

#include "mssplace/core/rng.hpp"
#include "mssplace/data/image_io.hpp"
#include "mssplace_app/synth/track.hpp"

namespace mssplace::synth {

struct LidarSpec {
  int beams = 16, azimuth = 720;
  float elevation_min = -20, elevation_max = 30;  ///< degrees; tilted up to see the facades
  float range = 40, crop = 25, height = 1.9f;
  float range_noise = 0.02f, dropout = 0.03f;
  int points = 4096;
};

/// [points x 3] float64, row-major, in [-1, 1].
inline std::vector<double> render_lidar(const Scene& sc, const VehiclePose& p, const LidarSpec& spec, Rng& rng) {
  std::vector<float> pts;
  pts.reserve(static_cast<std::size_t>(spec.beams) * spec.azimuth * 3 / 2);
  const float ch = std::cos(p.heading), sh = std::sin(p.heading);
  const Vec3 o{p.x, p.y, spec.height};
  for (int b = 0; b < spec.beams; ++b) {
    const float el = static_cast<float>(
        (spec.elevation_min + (spec.elevation_max - spec.elevation_min) * b / std::max(1, spec.beams - 1)) * M_PI / 180.0);
    const float ce = std::cos(el), se = std::sin(el);
    for (int a = 0; a < spec.azimuth; ++a) {
      const float az = static_cast<float>(2 * M_PI * a / spec.azimuth);
      const float ca = std::cos(az), sa = std::sin(az);
      // direction in the vehicle frame, then rotated by the heading
      const float vx = ce * ca, vy = ce * sa;
      const Vec3 d{vx * ch - vy * sh, vx * sh + vy * ch, se};
      const Hit h = sc.trace(o, d, spec.range);
      const bool drop = rng.bernoulli(spec.dropout);
      const float t = h.t + static_cast<float>(rng.normal(0, spec.range_noise));
      if (h.object < 0 || drop) continue;  // ground (removed), sky, dropped return
      const float px = vx * t, py = vy * t, pz = spec.height + se * t;
      if (std::abs(px) > spec.crop || std::abs(py) > spec.crop) continue;
      pts.insert(pts.end(), {px, py, pz});
    }
  }
  const std::size_t n = pts.size() / 3, m = static_cast<std::size_t>(spec.points);
  std::vector<std::size_t> pick(m);
  if (n == 0) {
    return std::vector<double>(m * 3, 0.0);
  } else if (n >= m) {  // a random subset (partial Fisher-Yates), kept in scan order
    std::vector<std::size_t> idx(n);
    for (std::size_t i = 0; i < n; ++i) idx[i] = i;
    for (std::size_t i = 0; i < m; ++i) std::swap(idx[i], idx[i + rng.below(n - i)]);
    std::copy_n(idx.begin(), m, pick.begin());
    std::sort(pick.begin(), pick.end());
  } else {  // every point, then random repeats
    for (std::size_t i = 0; i < m; ++i) pick[i] = i < n ? i : rng.below(n);
  }
  std::vector<double> out(m * 3);
  double mean[3] = {0, 0, 0};
  for (std::size_t i = 0; i < m; ++i)
    for (int c = 0; c < 3; ++c) mean[c] += pts[pick[i] * 3 + c];
  for (double& v : mean) v /= static_cast<double>(m);
  double maxabs = 0;
  for (std::size_t i = 0; i < m; ++i)
    for (int c = 0; c < 3; ++c) {
      out[i * 3 + c] = pts[pick[i] * 3 + c] - mean[c];
      maxabs = std::max(maxabs, std::abs(out[i * 3 + c]));
    }
  const double scale = std::max<double>(spec.crop, maxabs);
  for (double& v : out) v /= scale;
  return out;
}

struct CameraSpec {
  const char* name;  ///< Oxford camera name
  float yaw;         ///< relative to the heading (radians, left positive)
  float hfov;        ///< horizontal field of view (radians)
};
/// front (stereo_centre), left, rear, right: the Oxford camera names.
inline const std::array<CameraSpec, 4>& cameras() {
  static const std::array<CameraSpec, 4> c{{{"stereo_centre", 0.0f, 70.0f * static_cast<float>(M_PI) / 180},
                                            {"mono_left", static_cast<float>(M_PI) / 2, 90.0f * static_cast<float>(M_PI) / 180},
                                            {"mono_rear", static_cast<float>(M_PI), 70.0f * static_cast<float>(M_PI) / 180},
                                            {"mono_right", -static_cast<float>(M_PI) / 2, 90.0f * static_cast<float>(M_PI) / 180}}};
  return c;
}

/// How much of an entity a camera sees.
struct Visible {
  int pixels = 0;
  double mean_u = 0;  ///< mean column in [0, 1] (0 = left edge)
  float nearest = 1e9f;
};

struct CameraFrame {
  data::Image8 image;  ///< RGB
  data::Image8 mask;   ///< class ids
  std::map<int, Visible> visible;  ///< entity -> visibility (keyed by entity index, ordered)
};

namespace detail {
inline Rgb ground_color(Ground g, int season, float x, float y) {
  switch (g) {
    case Ground::road: return ((static_cast<int>(std::floor(x * 1.7f)) ^ static_cast<int>(std::floor(y * 1.7f))) & 1) ? Rgb{78, 78, 82} : Rgb{72, 72, 76};
    case Ground::marking: return {220, 220, 210};
    case Ground::sidewalk: return {158, 154, 148};
    case Ground::terrain:
    default:
      switch (season & 3) {
        case 0: return {86, 140, 62};
        case 1: return {128, 122, 60};
        case 2: return {200, 200, 205};
        default: return {100, 160, 70};
      }
  }
}
inline std::uint8_t ground_class(Ground g) {
  switch (g) {
    case Ground::road: return cls::road;
    case Ground::marking: return cls::lane_marking;
    case Ground::sidewalk: return cls::sidewalk;
    default: return cls::terrain;
  }
}
/// Facade colour: the wall colour with the building's window pattern.
inline Rgb facade(const Object& o, Vec3 hp, Vec3 n) {
  if (o.pattern == 0 || std::abs(n.z) > 0.5f) return o.color;
  const float u = (std::abs(n.x) > 0.5f ? hp.y : hp.x) + o.win_phase;
  const float fu = u / o.win_spacing - std::floor(u / o.win_spacing);
  const float fz = hp.z / 3.2f - std::floor(hp.z / 3.2f);
  if (hp.z < 1.0f) return o.color;
  bool win = false;
  switch (o.pattern) {
    case 1: win = fu > 0.3f && fu < 0.7f && fz > 0.35f && fz < 0.75f; break;
    case 2: win = fu > 0.38f && fu < 0.62f && fz > 0.15f && fz < 0.85f; break;
    case 3: win = fz > 0.4f && fz < 0.7f; break;
    case 4: win = fu < 0.15f; break;
    default: break;
  }
  if (o.pattern == 4) {  // vertical stripes in a darker shade of the wall colour
    return win ? Rgb{static_cast<std::uint8_t>(o.color[0] * 0.6f), static_cast<std::uint8_t>(o.color[1] * 0.6f),
                     static_cast<std::uint8_t>(o.color[2] * 0.6f)}
               : o.color;
  }
  return win ? o.win_color : o.color;
}
}  // namespace detail

inline CameraFrame render_camera(const TrackScene& ts, const TrackConditions& c, const VehiclePose& p,
                                 const CameraSpec& cam, int W, int H, Rng& rng, float height = 1.7f) {
  CameraFrame f;
  f.image = data::Image8(W, H, 3);
  f.mask = data::Image8(W, H, 1);
  const float yaw = p.heading + cam.yaw, pitch = -0.05f;
  const Vec3 fwd{std::cos(yaw) * std::cos(pitch), std::sin(yaw) * std::cos(pitch), std::sin(pitch)};
  const Vec3 right{std::sin(yaw), -std::cos(yaw), 0};
  const Vec3 up{-std::cos(yaw) * std::sin(pitch), -std::sin(yaw) * std::sin(pitch), std::cos(pitch)};
  const float tx = std::tan(cam.hfov / 2), ty = tx * static_cast<float>(H) / W;
  const Vec3 o{p.x, p.y, height};
  const Vec3 sun = normalized(c.sun);
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u) {
      const float sx = ((u + 0.5f) / W * 2 - 1) * tx, sy = (1 - (v + 0.5f) / H * 2) * ty;
      const Vec3 d = normalized(fwd + right * sx + up * sy);
      const Hit h = ts.scene.trace(o, d, 250.0f);
      float rgb[3];
      std::uint8_t id;
      if (h.object == -2) {
        const float k = std::clamp(d.z * 2.5f, 0.0f, 1.0f);
        for (int ch = 0; ch < 3; ++ch) rgb[ch] = c.sky_horizon[ch] * (1 - k) + c.sky_top[ch] * k;
        id = cls::sky;
      } else {
        const Vec3 hp = o + d * h.t;
        Rgb base;
        if (h.object == -1) {
          const Ground g = ts.scene.ground_at(hp.x, hp.y);
          base = detail::ground_color(g, c.season, hp.x, hp.y);
          id = detail::ground_class(g);
        } else {
          const Object& ob = ts.scene.objects[static_cast<std::size_t>(h.object)];
          base = ob.kind == Kind::building ? detail::facade(ob, hp, h.n) : ob.color;
          id = ob.cls;
          if (ob.entity >= 0) {
            auto& vis = f.visible[ob.entity];
            vis.mean_u = (vis.mean_u * vis.pixels + (u + 0.5) / W) / (vis.pixels + 1);
            ++vis.pixels;
            vis.nearest = std::min(vis.nearest, h.t);
          }
        }
        const float lambert = 0.55f + 0.45f * std::max(0.0f, dot(h.n, sun));
        const float haze = 1 - std::exp(-h.t / 160.0f);
        for (int ch = 0; ch < 3; ++ch) rgb[ch] = base[ch] * lambert * (1 - haze) + c.sky_horizon[ch] * haze;
      }
      std::uint8_t* px = &f.image.at(v, u, 0);
      for (int ch = 0; ch < 3; ++ch) {
        const float val = rgb[ch] * c.brightness * c.cast[ch] + static_cast<float>(rng.normal(0, c.noise));
        px[ch] = static_cast<std::uint8_t>(std::clamp(std::lround(val), 0L, 255L));
      }
      f.mask.at(v, u) = id;
    }
  return f;
}

}  // namespace mssplace::synth
