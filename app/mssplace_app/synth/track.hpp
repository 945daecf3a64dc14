#pragma once
// Tracks: one drive of the route. Each track draws its TrackConditions
// (season, light, colour cast, sky, noise, driving-line offsets) and builds its
// own scene from the static world: trees with the season's crowns, and the
// parked cars that are there this time (some removed, the others shifted,
// some replaced by a car of another colour).
#include <array>
#include <cmath>
#include <vector>

#include "mssplace/core/rng.hpp"
#include "mssplace_app/synth/world.hpp"

namespace mssplace::synth {

inline TrackConditions make_conditions(const World& w, int track, std::uint64_t seed) {
  Rng rng(seed * 0xD1B54A32D192ED03ull + 1000003ull * static_cast<std::uint64_t>(track + 1));
  TrackConditions c;
  const float a = w.cfg.appearance;
  c.seed = rng.next_u64();
  c.season = track % 4;
  c.brightness = static_cast<float>(1.0 + a * rng.uniform(-0.3, 0.15));
  for (auto& k : c.cast) k = static_cast<float>(1.0 + a * rng.uniform(-0.12, 0.12));
  const int weather = static_cast<int>(rng.below(3));  // clear, overcast, dusk
  if (weather == 0) c.sky_top = {80, 135, 215}, c.sky_horizon = {185, 210, 235};
  if (weather == 1) c.sky_top = {150, 155, 162}, c.sky_horizon = {200, 202, 205};
  if (weather == 2) c.sky_top = {70, 80, 140}, c.sky_horizon = {235, 160, 110};
  const double az = rng.uniform(0, 2 * M_PI), el = weather == 2 ? rng.uniform(0.08, 0.25) : rng.uniform(0.35, 1.1);
  c.sun = {static_cast<float>(std::cos(el) * std::cos(az)), static_cast<float>(std::cos(el) * std::sin(az)),
           static_cast<float>(std::sin(el))};
  c.noise = static_cast<float>(rng.uniform(2, 6));
  c.lateral_amp = static_cast<float>(rng.uniform(0.2, 1.0));
  c.lateral_phase = static_cast<float>(rng.uniform(0, 2 * M_PI));
  c.heading_amp = static_cast<float>(rng.uniform(0.01, 0.06));  // radians (0.6 - 3.4 degrees)
  c.heading_phase = static_cast<float>(rng.uniform(0, 2 * M_PI));
  c.start_offset = static_cast<float>(rng.uniform(0, 1));  // fraction of the keyframe spacing
  return c;
}

struct TrackScene {
  Scene scene;
  std::vector<Entity> entities;
};

inline Rgb crown_color(int season) {
  switch (season & 3) {
    case 0: return {58, 118, 48};
    case 1: return {175, 112, 40};
    case 2: return {105, 92, 78};
    default: return {112, 172, 82};
  }
}
inline float crown_scale(int season) {
  static const float s[] = {1.0f, 0.9f, 0.55f, 0.8f};
  return s[season & 3];
}

inline TrackScene make_track_scene(const World& w, const TrackConditions& c) {
  TrackScene ts{w.base, w.entities};
  Rng rng(c.seed ^ 0x5851F42D4C957F2Dull);
  for (const auto& t : w.trees) {
    const std::int32_t ent = static_cast<std::int32_t>(ts.entities.size());
    ts.entities.push_back({Kind::trunk, c.season, 0});
    Object trunk;
    trunk.prim = Prim::cylinder;
    trunk.kind = Kind::trunk;
    trunk.cls = cls::vegetation;
    trunk.color = {92, 70, 50};
    trunk.cx = t.x;
    trunk.cy = t.y;
    trunk.r = 0.22f;
    trunk.z0 = 0;
    trunk.z1 = t.trunk_h + 0.5f;
    trunk.entity = ent;
    ts.scene.objects.push_back(trunk);
    Object crown;
    crown.prim = Prim::sphere;
    crown.kind = Kind::crown;
    crown.cls = cls::vegetation;
    crown.color = crown_color(c.season);
    crown.r = t.crown_r * crown_scale(c.season) * static_cast<float>(rng.uniform(0.92, 1.08));
    crown.cx = t.x;
    crown.cy = t.y;
    crown.cz = t.trunk_h + crown.r;
    crown.entity = ent;
    ts.scene.objects.push_back(crown);
  }
  const auto& cp = car_palette();
  for (const auto& car : w.cars) {
    if (!rng.bernoulli(w.cfg.car_keep)) continue;
    const float shift = static_cast<float>(rng.uniform(-w.cfg.car_move, w.cfg.car_move));
    const int col = rng.bernoulli(0.25) ? static_cast<int>(rng.below(cp.size())) : car.color;
    Object o;
    o.prim = Prim::box;
    o.kind = Kind::car;
    o.cls = cls::car;
    o.color = cp[static_cast<std::size_t>(col)].rgb;
    const float hl = 2.1f, hw = 0.9f;
    const float x = car.x + (car.along_x ? shift : 0), y = car.y + (car.along_x ? 0 : shift);
    o.x0 = x - (car.along_x ? hl : hw);
    o.x1 = x + (car.along_x ? hl : hw);
    o.y0 = y - (car.along_x ? hw : hl);
    o.y1 = y + (car.along_x ? hw : hl);
    o.z0 = 0;
    o.z1 = static_cast<float>(rng.uniform(1.4, 1.6));
    o.entity = static_cast<std::int32_t>(ts.entities.size());
    ts.entities.push_back({Kind::car, col, 0});
    ts.scene.objects.push_back(o);
  }
  ts.scene.build_index();
  return ts;
}

/// A vehicle pose on the route: position (x = easting, y = northing) and heading (radians from +x).
struct VehiclePose {
  float x = 0, y = 0, heading = 0;
};

/// Centreline point and tangent heading at arc length s (wrapped), headings blended over 6 m at corners.
inline VehiclePose route_at(const World& w, float s) {
  const auto& r = w.route;
  const std::size_t n = r.size();
  s = std::fmod(s, w.route_length);
  if (s < 0) s += w.route_length;
  auto head = [&](std::size_t k) {
    const auto& a = r[k % n];
    const auto& b = r[(k + 1) % n];
    return std::atan2(b[1] - a[1], b[0] - a[0]);
  };
  // segment k holding s, and its start (arc length)
  std::size_t k = 0;
  float start = 0, len = 0;
  for (; k < n; ++k) {
    const auto& a = r[k];
    const auto& b = r[(k + 1) % n];
    len = std::hypot(b[0] - a[0], b[1] - a[1]);
    if (s < start + len || k + 1 == n) break;
    start += len;
  }
  const auto& a = r[k];
  const auto& b = r[(k + 1) % n];
  const float f = len > 0 ? (s - start) / len : 0.0f;
  VehiclePose p{a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]), head(k)};
  constexpr float blend = 6.0f;
  auto mix = [](float h0, float h1, float t) {
    float d = h1 - h0;
    while (d > static_cast<float>(M_PI)) d -= static_cast<float>(2 * M_PI);
    while (d < -static_cast<float>(M_PI)) d += static_cast<float>(2 * M_PI);
    return h0 + d * t;
  };
  const float into = s - start, left = start + len - s;
  if (left < blend) p.heading = mix(head(k), head(k + 1), 0.5f * (1 - left / blend));
  else if (into < blend) p.heading = mix(head(k + n - 1), head(k), 0.5f + 0.5f * into / blend);
  return p;
}

/// The vehicle's pose for a track at arc length s: right-hand lane, with the
/// track's slowly varying lateral and heading offsets.
inline VehiclePose drive_at(const World& w, const TrackConditions& c, float s) {
  VehiclePose p = route_at(w, s);
  const float ph = 2 * static_cast<float>(M_PI) * s / 137.0f;
  const float lat = detail::lane + c.lateral_amp * std::sin(ph + c.lateral_phase);
  // right of travel direction = (sin h, -cos h)
  p.x += lat * std::sin(p.heading);
  p.y -= lat * std::cos(p.heading);
  p.heading += c.heading_amp * std::sin(1.7f * ph + c.heading_phase);
  return p;
}

}  // namespace mssplace::synth
