#pragma once
// The procedural town of `mssplace synth` (docs/synthetic-world.md):
// a grid road network (gx x gy intersections, `block` metres apart) driven as
// one closed loop; along every street side a frontage of buildings (varied
// size, colour, facade pattern), street trees, lamp poles, signs and parking
// slots. Some frontages repeat one of a few "terrace" templates exactly (same
// geometry, other colours): there LiDAR alone is confusable and appearance
// disambiguates. Per track (TrackConditions) the lighting, colour cast, sky,
// season (tree crowns and grass), parked cars and the driving line change.
#include <array>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "mssplace/core/error.hpp"
#include "mssplace/core/rng.hpp"
#include "mssplace_app/synth/scene.hpp"

namespace mssplace::synth {

/// Semantic class ids: the Mapillary Vistas v1.2 ids of the classes we draw.
namespace cls {
inline constexpr std::uint8_t road = 13, sidewalk = 15, building = 17, lane_marking = 24, sky = 27, terrain = 29,
                              vegetation = 30, pole = 45, sign = 50, car = 55;
}

struct NamedColor {
  const char* name;
  Rgb rgb;
};
inline const std::vector<NamedColor>& building_palette() {
  static const std::vector<NamedColor> p{{"red", {165, 55, 45}},    {"orange", {205, 125, 60}}, {"yellow", {215, 190, 90}},
                                         {"beige", {205, 185, 150}}, {"white", {228, 226, 220}}, {"grey", {125, 125, 132}},
                                         {"blue", {70, 100, 165}},   {"green", {80, 135, 90}},   {"brown", {120, 82, 58}},
                                         {"pink", {212, 140, 152}}};
  return p;
}
inline const std::vector<NamedColor>& car_palette() {
  static const std::vector<NamedColor> p{{"white", {235, 235, 235}}, {"black", {25, 25, 28}},  {"silver", {170, 172, 178}},
                                         {"red", {180, 30, 30}},     {"blue", {35, 60, 160}},  {"green", {40, 110, 60}},
                                         {"yellow", {225, 195, 40}}};
  return p;
}
inline const std::vector<NamedColor>& sign_palette() {
  static const std::vector<NamedColor> p{
      {"red", {200, 30, 30}}, {"blue", {30, 70, 190}}, {"yellow", {240, 200, 30}}, {"green", {30, 140, 60}}, {"white", {240, 240, 240}}};
  return p;
}

struct WorldConfig {
  std::string preset = "small";
  int grid_x = 8, grid_y = 4;  ///< intersections (grid_x even: the route is a Hamiltonian loop)
  float block = 70;            ///< metres between intersections
  int tracks = 5;              ///< drives of the route; the last one is the validation track
  int image_w = 80, image_h = 64;
  int lidar_beams = 16, lidar_azimuth = 720;
  float lidar_range = 40, crop = 25;  ///< metres; the submap keeps |x|,|y| <= crop (vehicle frame)
  float train_spacing = 10, test_spacing = 20;
  int test_boxes = 4;
  float box_half = 60;
  float terrace_p = 0.5f;      ///< share of frontages that copy a terrace template
  int terrace_templates = 3;
  float car_keep = 0.7f, car_move = 1.5f;  ///< per track: chance a parked car is there; max shift (m)
  float appearance = 1.0f;     ///< strength of the per-track appearance change
  int points = 4096;
  float text_vagueness = 0.55f;  ///< how often details are left out of descriptions (synth/text.hpp)
};

inline WorldConfig preset_config(const std::string& name) {
  WorldConfig c;
  c.preset = name;
  if (name == "tiny") {
    c.grid_x = 4;
    c.grid_y = 2;
    c.block = 50;
    c.tracks = 3;
    c.image_w = 48;
    c.image_h = 32;
    c.lidar_beams = 8;
    c.lidar_azimuth = 360;
    c.test_boxes = 1;
    c.box_half = 35;
  } else if (name == "small") {
  } else if (name == "full") {
    c.grid_x = 10;
    c.grid_y = 6;
    c.block = 80;
    c.tracks = 8;
    c.image_w = 96;
    c.image_h = 64;
    c.lidar_beams = 32;
    c.lidar_azimuth = 1024;
    c.test_boxes = 5;
    c.terrace_p = 0.65f;
    c.car_keep = 0.6f;
    c.car_move = 2.5f;
    c.appearance = 1.4f;
  } else {
    fail<ValueError>("synth: unknown preset '", name, "' (expected tiny, small or full)");
  }
  return c;
}

/// A thing text can mention (buildings, trees, poles, signs, cars).
struct Entity {
  Kind kind = Kind::building;
  int color = 0;    ///< index into the kind's palette
  int storeys = 0;  ///< buildings
};

struct TreeSpec {
  float x, y, trunk_h, crown_r;
};
struct CarSlot {
  float x, y;
  bool along_x;  ///< car axis along x
  int color;
};

struct World {
  WorldConfig cfg;
  Scene base;  ///< ground, buildings, poles, signs (no trees, no cars)
  std::vector<Entity> entities;
  std::vector<TreeSpec> trees;
  std::vector<CarSlot> cars;
  std::vector<std::array<float, 2>> route;  ///< closed loop of intersection centres (x = easting, y = northing)
  float route_length = 0;
  std::vector<std::array<float, 2>> boxes;  ///< test-region centres
  static constexpr double base_northing = 5735000.0, base_easting = 620000.0;
};

/// Per-track appearance and driving.
struct TrackConditions {
  int season = 0;  ///< 0 summer, 1 autumn, 2 winter, 3 spring
  float brightness = 1;
  std::array<float, 3> cast{1, 1, 1};
  Rgb sky_top{90, 140, 210}, sky_horizon{190, 210, 230};
  Vec3 sun{0.5f, 0.3f, 0.8f};
  float noise = 3;  ///< image noise sigma (0-255 scale)
  float lateral_amp = 0.5f, lateral_phase = 0, heading_amp = 0.03f, heading_phase = 0;
  float start_offset = 0;  ///< metres along the route of the first keyframe (within one spacing)
  std::uint64_t seed = 0;
};

inline const char* season_name(int s) {
  static const char* n[] = {"summer", "autumn", "winter", "spring"};
  return n[s & 3];
}

namespace detail {
constexpr float road_half = 5.0f, sidewalk_out = 7.5f, lane = 1.75f, park = 4.0f;

struct FrontItem {
  float u0, u1, depth;  // along range, depth from setback
  int storeys;
  float inset;  // extra setback of this building (facades are not one flat line)
};
struct FrontTemplate {
  float setback;
  std::vector<FrontItem> buildings;
  std::vector<float> trees, poles;
};

inline FrontTemplate make_frontage(Rng& rng, float len) {
  FrontTemplate t;
  t.setback = static_cast<float>(rng.uniform(8.0, 10.0));
  float u = static_cast<float>(rng.uniform(0, 4));
  while (u < len - 5) {
    float w = static_cast<float>(rng.uniform(7, 22));
    if (u + w > len) w = len - u;
    if (w < 5) break;
    const float inset = rng.bernoulli(0.5) ? 0.0f : static_cast<float>(rng.uniform(0.5, 4.0));
    t.buildings.push_back({u, u + w, static_cast<float>(rng.uniform(7, 14)), 1 + static_cast<int>(rng.below(6)), inset});
    u += w + (rng.bernoulli(0.35) ? static_cast<float>(rng.uniform(2, 9)) : 0.0f);
  }
  for (float a = static_cast<float>(rng.uniform(2, 10)); a < len; a += static_cast<float>(rng.uniform(7, 22)))
    if (rng.bernoulli(0.7)) t.trees.push_back(a);
  for (float a = static_cast<float>(rng.uniform(3, 15)); a < len; a += static_cast<float>(rng.uniform(20, 35)))
    t.poles.push_back(a);
  return t;
}
}  // namespace detail

/// Builds the static town. Same config and seed -> same world.
inline World make_world(const WorldConfig& cfg, std::uint64_t seed) {
  using namespace detail;
  MSSPLACE_CHECK(cfg.grid_x >= 2 && cfg.grid_x % 2 == 0 && cfg.grid_y >= 2, ValueError,
                 "synth: grid must be at least 2x2 with an even x count, got ", cfg.grid_x, "x", cfg.grid_y);
  World w;
  w.cfg = cfg;
  Rng rng(seed * 0x9E3779B97F4A7C15ull + 17);
  const float B = cfg.block, X1 = (cfg.grid_x - 1) * B, Y1 = (cfg.grid_y - 1) * B;
  // Ground raster.
  Scene& s = w.base;
  s.gres = 0.5f;
  s.gx0 = -B;
  s.gy0 = -B;
  s.gw = static_cast<int>((X1 + 2 * B) / s.gres);
  s.gh = static_cast<int>((Y1 + 2 * B) / s.gres);
  s.ground.assign(static_cast<std::size_t>(s.gw) * s.gh, Ground::terrain);
  for (int j = 0; j < s.gh; ++j)
    for (int i = 0; i < s.gw; ++i) {
      const float x = s.gx0 + (i + 0.5f) * s.gres, y = s.gy0 + (j + 0.5f) * s.gres;
      float best = 1e9f, along = 0;
      if (y >= -sidewalk_out && y <= Y1 + sidewalk_out)
        for (int k = 0; k < cfg.grid_x; ++k)
          if (std::abs(x - k * B) < best) best = std::abs(x - k * B), along = y;
      if (x >= -sidewalk_out && x <= X1 + sidewalk_out)
        for (int k = 0; k < cfg.grid_y; ++k)
          if (std::abs(y - k * B) < best) best = std::abs(y - k * B), along = x;
      Ground g = Ground::terrain;
      if (best < 0.12f && std::fmod(along + 1000.0f, 6.0f) < 3.0f) g = Ground::marking;
      else if (best < road_half) g = Ground::road;
      else if (best < sidewalk_out) g = Ground::sidewalk;
      s.ground[static_cast<std::size_t>(j) * s.gw + i] = g;
    }
  // Terrace templates: identical geometry wherever they are used.
  const float front_len = B - 2 * (sidewalk_out + 1.5f);
  std::vector<FrontTemplate> templates;
  for (int k = 0; k < cfg.terrace_templates; ++k) templates.push_back(make_frontage(rng, front_len));
  const auto& bp = building_palette();
  // Street segments: horizontal (along x) and vertical (along y); both sides of each.
  struct Seg {
    float ax, ay;
    bool along_x;
  };
  std::vector<Seg> segs;
  for (int j = 0; j < cfg.grid_y; ++j)
    for (int i = 0; i + 1 < cfg.grid_x; ++i) segs.push_back({i * B, j * B, true});
  for (int i = 0; i < cfg.grid_x; ++i)
    for (int j = 0; j + 1 < cfg.grid_y; ++j) segs.push_back({i * B, j * B, false});
  const float max_depth = B / 2 - 10.5f;
  for (const auto& sg : segs)
    for (int side : {-1, 1}) {
      const bool templ = rng.bernoulli(cfg.terrace_p);
      FrontTemplate ft = templ ? templates[rng.below(templates.size())] : make_frontage(rng, front_len);
      const float u0 = sidewalk_out + 1.5f;
      // (along, across) -> (x, y)
      auto place = [&](float a, float c) -> std::array<float, 2> {
        return sg.along_x ? std::array<float, 2>{sg.ax + u0 + a, sg.ay + side * c}
                          : std::array<float, 2>{sg.ax + side * c, sg.ay + u0 + a};
      };
      for (const auto& b : ft.buildings) {
        Object o;
        o.prim = Prim::box;
        o.kind = Kind::building;
        o.cls = cls::building;
        const int col = static_cast<int>(rng.below(bp.size()));
        o.color = bp[static_cast<std::size_t>(col)].rgb;
        const float d = std::min(b.depth, max_depth - b.inset);
        auto p0 = place(b.u0, ft.setback + b.inset), p1 = place(b.u1, ft.setback + b.inset + d);
        o.x0 = std::min(p0[0], p1[0]);
        o.x1 = std::max(p0[0], p1[0]);
        o.y0 = std::min(p0[1], p1[1]);
        o.y1 = std::max(p0[1], p1[1]);
        o.z0 = 0;
        o.z1 = 3.2f * b.storeys + static_cast<float>(templ ? 0.6 : rng.uniform(0.2, 1.5));
        o.pattern = static_cast<std::uint8_t>(rng.below(5));
        o.win_spacing = static_cast<float>(rng.uniform(2.2, 4.5));
        o.win_phase = static_cast<float>(rng.uniform(0, 3));
        const int wc = static_cast<int>(rng.below(3));
        o.win_color = wc == 0 ? Rgb{35, 45, 70} : wc == 1 ? Rgb{20, 20, 24} : Rgb{150, 175, 200};
        o.entity = static_cast<std::int32_t>(w.entities.size());
        w.entities.push_back({Kind::building, col, b.storeys});
        s.objects.push_back(o);
      }
      for (float a : ft.trees) {
        auto p = place(a, 6.3f);
        w.trees.push_back({p[0], p[1], static_cast<float>(templ ? 2.6 : rng.uniform(2.0, 3.5)),
                           static_cast<float>(templ ? 2.2 : rng.uniform(1.5, 3.0))});
      }
      for (float a : ft.poles) {
        auto p = place(a, 5.4f);
        Object o;
        o.prim = Prim::cylinder;
        o.kind = Kind::pole;
        o.cls = cls::pole;
        o.color = {105, 105, 112};
        o.cx = p[0];
        o.cy = p[1];
        o.r = 0.13f;
        o.z0 = 0;
        o.z1 = static_cast<float>(templ ? 6.5 : rng.uniform(5, 8));
        o.entity = static_cast<std::int32_t>(w.entities.size());
        w.entities.push_back({Kind::pole, 0, 0});
        s.objects.push_back(o);
        if (rng.bernoulli(0.4)) {  // a sign on its own short post next to the pole
          const int sc = static_cast<int>(rng.below(sign_palette().size()));
          auto q = place(a + 1.2f, 5.6f);
          Object post = o;
          post.cx = q[0];
          post.cy = q[1];
          post.r = 0.05f;
          post.z1 = 2.2f;
          post.entity = static_cast<std::int32_t>(w.entities.size());
          w.entities.push_back({Kind::sign, sc, 0});
          s.objects.push_back(post);
          Object plate;
          plate.prim = Prim::box;
          plate.kind = Kind::sign;
          plate.cls = cls::sign;
          plate.color = sign_palette()[static_cast<std::size_t>(sc)].rgb;
          const float hw = 0.4f, th = 0.04f;
          if (sg.along_x) {  // plate faces along the street (x)
            plate.x0 = q[0] - th, plate.x1 = q[0] + th, plate.y0 = q[1] - hw, plate.y1 = q[1] + hw;
          } else {
            plate.x0 = q[0] - hw, plate.x1 = q[0] + hw, plate.y0 = q[1] - th, plate.y1 = q[1] + th;
          }
          plate.z0 = 2.2f;
          plate.z1 = 3.0f;
          plate.entity = post.entity;
          s.objects.push_back(plate);
        }
      }
      for (float a = static_cast<float>(rng.uniform(1, 6)); a < front_len - 4; a += static_cast<float>(rng.uniform(5.5, 14))) {
        auto p = place(a + 2.1f, park);
        w.cars.push_back({p[0], p[1], sg.along_x, static_cast<int>(rng.below(car_palette().size()))});
      }
    }
  s.build_index();
  // Route: bottom row left to right, then a serpentine over the columns back to the start.
  const int gx = cfg.grid_x, gy = cfg.grid_y;
  for (int i = 0; i < gx; ++i) w.route.push_back({i * B, 0});
  for (int i = gx - 1; i >= 0; --i) {
    const bool up = (gx - 1 - i) % 2 == 0;
    for (int k = 1; k < gy; ++k) w.route.push_back({i * B, (up ? k : gy - k) * B});
  }
  // the serpentine ends at (0, B) whose next point is the start (0, 0): the loop is closed.
  w.route_length = 0;
  for (std::size_t k = 0; k < w.route.size(); ++k) {
    const auto& a = w.route[k];
    const auto& b = w.route[(k + 1) % w.route.size()];
    w.route_length += std::hypot(b[0] - a[0], b[1] - a[1]);
  }
  return w;
}

}  // namespace mssplace::synth
