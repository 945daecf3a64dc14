#pragma once
// Scene and ray casting for the synthetic world: a flat ground (z = 0) whose
// class (road, lane marking, sidewalk, terrain) comes from a 0.5 m raster, and
// objects made of three primitives (axis-aligned boxes, vertical cylinders,
// spheres) indexed by a uniform 2-D grid walked with a DDA (Amanatides & Woo).
// Everything is float and single-threaded per ray, so a ray's result does not
// depend on how rays are spread over threads.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

namespace mssplace::synth {

struct Vec3 {
  float x = 0, y = 0, z = 0;
};
inline Vec3 operator+(Vec3 a, Vec3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline Vec3 operator-(Vec3 a, Vec3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline Vec3 operator*(Vec3 a, float s) { return {a.x * s, a.y * s, a.z * s}; }
inline float dot(Vec3 a, Vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline Vec3 normalized(Vec3 a) {
  const float n = std::sqrt(dot(a, a));
  return n > 0 ? a * (1.0f / n) : a;
}

using Rgb = std::array<std::uint8_t, 3>;

enum class Prim : std::uint8_t { box, cylinder, sphere };
/// What an object is (drives class id, shading and text).
enum class Kind : std::uint8_t { building, trunk, crown, pole, sign, car };

struct Object {
  Prim prim = Prim::box;
  Kind kind = Kind::building;
  std::uint8_t cls = 0;  ///< semantic class id (classes.hpp)
  Rgb color{128, 128, 128};
  // box: [x0,x1]x[y0,y1]x[z0,z1]; cylinder: centre (cx,cy), radius r, z in [z0,z1]; sphere: centre, r.
  float x0 = 0, y0 = 0, z0 = 0, x1 = 0, y1 = 0, z1 = 0;
  float cx = 0, cy = 0, cz = 0, r = 0;
  // facade pattern (buildings): window grid along the wall and per storey.
  std::uint8_t pattern = 0;  ///< 0 none, 1 square windows, 2 tall windows, 3 wide bands, 4 stripes
  float win_spacing = 3, win_phase = 0;
  Rgb win_color{40, 50, 70};
  std::int32_t entity = -1;  ///< index into World::entities (text generation)

  float min_x() const { return prim == Prim::box ? x0 : cx - r; }
  float max_x() const { return prim == Prim::box ? x1 : cx + r; }
  float min_y() const { return prim == Prim::box ? y0 : cy - r; }
  float max_y() const { return prim == Prim::box ? y1 : cy + r; }
  float top() const { return prim == Prim::sphere ? cz + r : z1; }
};

/// Ground classes of the raster.
enum class Ground : std::uint8_t { terrain, road, marking, sidewalk };

struct Hit {
  float t = std::numeric_limits<float>::infinity();
  Vec3 n;           ///< surface normal
  int object = -1;  ///< index into Scene::objects; -1 ground; -2 nothing (sky)
};

class Scene {
 public:
  std::vector<Object> objects;
  // ground raster
  float gx0 = 0, gy0 = 0, gres = 0.5f;
  int gw = 0, gh = 0;
  std::vector<Ground> ground;

  Ground ground_at(float x, float y) const {
    const int i = static_cast<int>(std::floor((x - gx0) / gres)), j = static_cast<int>(std::floor((y - gy0) / gres));
    if (i < 0 || j < 0 || i >= gw || j >= gh) return Ground::terrain;
    return ground[static_cast<std::size_t>(j) * gw + i];
  }

  /// Builds the object grid; call after objects change.
  void build_index(float cell = 4.0f) {
    cell_ = cell;
    float mx0 = gx0, my0 = gy0, mx1 = gx0 + gw * gres, my1 = gy0 + gh * gres;
    zmax_ = 0;
    for (const auto& o : objects) {
      mx0 = std::min(mx0, o.min_x());
      my0 = std::min(my0, o.min_y());
      mx1 = std::max(mx1, o.max_x());
      my1 = std::max(my1, o.max_y());
      zmax_ = std::max(zmax_, o.top());
    }
    ox_ = mx0 - cell;
    oy_ = my0 - cell;
    nx_ = static_cast<int>(std::ceil((mx1 - ox_) / cell)) + 2;
    ny_ = static_cast<int>(std::ceil((my1 - oy_) / cell)) + 2;
    std::vector<std::vector<std::int32_t>> cells(static_cast<std::size_t>(nx_) * ny_);
    for (std::size_t k = 0; k < objects.size(); ++k) {
      const auto& o = objects[k];
      const int i0 = cx_of(o.min_x()), i1 = cx_of(o.max_x()), j0 = cy_of(o.min_y()), j1 = cy_of(o.max_y());
      for (int j = j0; j <= j1; ++j)
        for (int i = i0; i <= i1; ++i) cells[static_cast<std::size_t>(j) * nx_ + i].push_back(static_cast<std::int32_t>(k));
    }
    start_.assign(cells.size() + 1, 0);
    items_.clear();
    for (std::size_t c = 0; c < cells.size(); ++c) {
      start_[c] = static_cast<std::int32_t>(items_.size());
      items_.insert(items_.end(), cells[c].begin(), cells[c].end());
    }
    start_[cells.size()] = static_cast<std::int32_t>(items_.size());
  }

  /// Nearest hit of the ray o + t d (d unit length), 0 < t <= tmax.
  Hit trace(Vec3 o, Vec3 d, float tmax) const {
    Hit best;
    float tlim = tmax;
    bool ground_hit = false;
    if (d.z < -1e-6f) {
      const float tg = -o.z / d.z;
      if (tg < tlim) {
        tlim = tg;
        ground_hit = true;
      }
    } else if (d.z > 1e-6f && o.z < zmax_) {
      tlim = std::min(tlim, (zmax_ - o.z) / d.z);
    } else if (d.z > 1e-6f) {
      tlim = 0;
    }
    // 2-D DDA over the cells the ray's footprint crosses.
    int i = cx_of(o.x), j = cy_of(o.y);
    const int si = d.x > 0 ? 1 : -1, sj = d.y > 0 ? 1 : -1;
    const float inv_x = std::abs(d.x) > 1e-9f ? 1.0f / d.x : std::numeric_limits<float>::infinity();
    const float inv_y = std::abs(d.y) > 1e-9f ? 1.0f / d.y : std::numeric_limits<float>::infinity();
    float tx = std::abs(d.x) > 1e-9f ? ((ox_ + (i + (si > 0)) * cell_) - o.x) * inv_x : std::numeric_limits<float>::infinity();
    float ty = std::abs(d.y) > 1e-9f ? ((oy_ + (j + (sj > 0)) * cell_) - o.y) * inv_y : std::numeric_limits<float>::infinity();
    const float dtx = std::abs(cell_ * inv_x), dty = std::abs(cell_ * inv_y);
    float t_enter = 0;
    while (t_enter <= tlim && t_enter < best.t) {
      if (i < 0 || j < 0 || i >= nx_ || j >= ny_) break;
      const std::size_t c = static_cast<std::size_t>(j) * nx_ + i;
      for (std::int32_t k = start_[c]; k < start_[c + 1]; ++k) {
        const int id = items_[static_cast<std::size_t>(k)];
        intersect(objects[static_cast<std::size_t>(id)], o, d, std::min(tlim, best.t), id, best);
      }
      if (tx < ty) {
        t_enter = tx;
        tx += dtx;
        i += si;
      } else {
        t_enter = ty;
        ty += dty;
        j += sj;
      }
    }
    if (best.object >= 0) return best;
    if (ground_hit) {
      best.t = tlim;
      best.n = {0, 0, 1};
      best.object = -1;
      return best;
    }
    best.object = -2;
    return best;
  }

 private:
  int cx_of(float x) const { return std::clamp(static_cast<int>(std::floor((x - ox_) / cell_)), 0, nx_ - 1); }
  int cy_of(float y) const { return std::clamp(static_cast<int>(std::floor((y - oy_) / cell_)), 0, ny_ - 1); }

  static void intersect(const Object& ob, Vec3 o, Vec3 d, float tmax, int id, Hit& best) {
    constexpr float eps = 1e-4f;
    if (ob.prim == Prim::box) {
      float t0 = eps, t1 = tmax;
      int axis = -1;
      bool neg = false;
      const float lo[3] = {ob.x0, ob.y0, ob.z0}, hi[3] = {ob.x1, ob.y1, ob.z1};
      const float oo[3] = {o.x, o.y, o.z}, dd[3] = {d.x, d.y, d.z};
      for (int a = 0; a < 3; ++a) {
        if (std::abs(dd[a]) < 1e-9f) {
          if (oo[a] < lo[a] || oo[a] > hi[a]) return;
          continue;
        }
        const float inv = 1.0f / dd[a];
        float ta = (lo[a] - oo[a]) * inv, tb = (hi[a] - oo[a]) * inv;
        bool n = true;  // entering through the low face -> normal points to -axis
        if (ta > tb) {
          std::swap(ta, tb);
          n = false;
        }
        if (ta > t0) {
          t0 = ta;
          axis = a;
          neg = n;
        }
        t1 = std::min(t1, tb);
        if (t0 > t1) return;
      }
      if (axis < 0 || t0 >= best.t) return;
      best.t = t0;
      best.object = id;
      best.n = {0, 0, 0};
      (axis == 0 ? best.n.x : axis == 1 ? best.n.y : best.n.z) = neg ? -1.0f : 1.0f;
    } else if (ob.prim == Prim::cylinder) {
      const float px = o.x - ob.cx, py = o.y - ob.cy;
      const float a = d.x * d.x + d.y * d.y;
      if (a > 1e-12f) {
        const float b = px * d.x + py * d.y, c = px * px + py * py - ob.r * ob.r;
        const float disc = b * b - a * c;
        if (disc >= 0) {
          const float t = (-b - std::sqrt(disc)) / a;
          if (t > eps && t < tmax && t < best.t) {
            const float z = o.z + t * d.z;
            if (z >= ob.z0 && z <= ob.z1) {
              best.t = t;
              best.object = id;
              best.n = normalized({px + t * d.x, py + t * d.y, 0});
              return;
            }
          }
        }
      }
      if (d.z < 0 && o.z > ob.z1) {  // top cap
        const float t = (ob.z1 - o.z) / d.z;
        const float hx = px + t * d.x, hy = py + t * d.y;
        if (t > eps && t < tmax && t < best.t && hx * hx + hy * hy <= ob.r * ob.r) {
          best.t = t;
          best.object = id;
          best.n = {0, 0, 1};
        }
      }
    } else {
      const Vec3 p = o - Vec3{ob.cx, ob.cy, ob.cz};
      const float b = dot(p, d), c = dot(p, p) - ob.r * ob.r;
      const float disc = b * b - c;
      if (disc < 0) return;
      const float t = -b - std::sqrt(disc);
      if (t > eps && t < tmax && t < best.t) {
        best.t = t;
        best.object = id;
        best.n = normalized(p + d * t);
      }
    }
  }

  float cell_ = 4, ox_ = 0, oy_ = 0, zmax_ = 0;
  int nx_ = 1, ny_ = 1;
  std::vector<std::int32_t> start_{0, 0}, items_;
};

}  // namespace mssplace::synth
