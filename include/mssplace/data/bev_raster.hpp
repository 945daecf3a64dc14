#pragma once
// A LiDAR scan (sensor frame: x forward, y left, z up; metres) -> a BEVPlace bird's-eye-view
// density image (Luo et al., ICCV 2023; BEVPlace's data/gen_bev_images.py), 8-bit grey,
// the layout of the images in BEVPlace's KITTI folders (151 x 151 with the defaults):
//   1. keep points with |x|, |y|, |z| < crop (25 m);
//   2. voxel down-sampling at `voxel` (0.4 m): one point per occupied voxel, the mean of
//      its points. The grid is anchored like Open3D's voxel_down_sample (at the cloud's
//      minimum corner - voxel / 2; the repository's current script) or at the origin
//      (PCL's VoxelGrid; its first script);
//   3. drop voxel points with z <= min_z (see below);
//   4. pixel (row, col) = (h - i(x / cell), h - i(y / cell)), h = floor(range / cell), with
//      i = truncation toward zero (the first script's int()) or floor (the current script);
//      image side 2h + 1 (range 30 m: 151 pixels); points outside are skipped;
//   5. count voxel points per pixel, capped at max_count (10); optionally zero cells
//      holding one point (the current script does; the published images do not);
//   6. value = round(count * 10 / (max count * 10) * 255), ties to even (cv2.imwrite's
//      conversion of the float image).
// The published images were not made by the script in the repository (its range gives
// 201 pixels), so the defaults are the choices that agree best with three published
// KITTI 00 images (docs/bev-rasteriser.md gives the measured agreement for each choice).
// min_z = -1.2 m (about 0.5 m above the road for the HDL-64E mounted at 1.73 m) was fitted
// on those same images: the published images leave out nearly all ground-only cells.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <exception>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "mssplace/core/error.hpp"
#include "mssplace/core/parallel.hpp"
#include "mssplace/core/tensor.hpp"
#include "mssplace/data/cloud_io.hpp"
#include "mssplace/data/image_io.hpp"

namespace mssplace::data {

enum class VoxelAnchor { min_bound, origin };
enum class CellIndex { truncate, floor };

struct BevRasterOptions {
  double voxel = 0.4;              ///< voxel down-sampling step (m); <= 0: no down-sampling
  VoxelAnchor anchor = VoxelAnchor::min_bound;
  double crop = 25;                ///< keep |x|, |y|, |z| < crop (m)
  double min_z = -1.2;             ///< drop voxel points with z <= min_z (m); -inf: keep all
  double cell = 0.4;               ///< pixel size (m)
  double range = 30;               ///< image half-width (m): side 2 floor(range / cell) + 1
  CellIndex index = CellIndex::truncate;
  int max_count = 10;              ///< per-pixel count cap
  bool drop_singletons = false;    ///< zero pixels holding a single voxel point

  int side() const { return 2 * static_cast<int>(std::floor(range / cell)) + 1; }
  void validate() const {
    auto pos = [](double v) { return std::isfinite(v) && v > 0; };
    MSSPLACE_CHECK(std::isfinite(voxel), ValueError, "BevRasterOptions: voxel must be finite, got ", voxel);
    MSSPLACE_CHECK(pos(crop) && pos(cell) && pos(range), ValueError, "BevRasterOptions: crop (", crop, "), cell (",
                   cell, ") and range (", range, ") must be positive");
    MSSPLACE_CHECK(!std::isnan(min_z), ValueError, "BevRasterOptions: min_z is NaN");
    MSSPLACE_CHECK(max_count >= 1 && max_count <= 25, ValueError, "BevRasterOptions: max_count must be in 1..25 "
                   "(count * 10 is an 8-bit value), got ", max_count);
    MSSPLACE_CHECK(voxel <= 0 || crop / voxel < double(1 << 19), ValueError, "BevRasterOptions: crop / voxel = ",
                   crop / voxel, " is too fine a voxel grid");
    MSSPLACE_CHECK(range / cell <= 4096, ValueError, "BevRasterOptions: range / cell = ", range / cell,
                   " gives an image over 8193 pixels wide");
  }
};

/// The options as the JSON object stored in a checkpoint's configuration (io::RunConfig::bev).
inline nlohmann::json bev_options_to_json(const BevRasterOptions& o) {
  nlohmann::json j = {{"voxel", o.voxel},
                      {"anchor", o.anchor == VoxelAnchor::min_bound ? "min_bound" : "origin"},
                      {"crop", o.crop},
                      {"cell", o.cell},
                      {"range", o.range},
                      {"index", o.index == CellIndex::truncate ? "truncate" : "floor"},
                      {"max_count", o.max_count},
                      {"drop_singletons", o.drop_singletons}};
  if (std::isfinite(o.min_z)) j["min_z"] = o.min_z;  // absent: no height cut (JSON has no -inf)
  return j;
}

/// Options from such an object; unknown keys and bad values are IoErrors naming `source`.
/// Absent keys keep their defaults, except min_z: absent means no height cut (see bev_options_to_json).
inline BevRasterOptions bev_options_from_json(const nlohmann::json& j, const std::string& source) {
  auto bad = [&](const std::string& key, const std::string& why) -> void {
    fail<IoError>(source, ": BEV rasteriser option '", key, "' ", why);
  };
  if (!j.is_object()) fail<IoError>(source, ": BEV rasteriser options are not a JSON object: ", j.dump());
  BevRasterOptions o;
  o.min_z = -std::numeric_limits<double>::infinity();
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string& k = it.key();
    auto num = [&]() -> double {
      if (!it->is_number()) bad(k, "must be a number, got " + it->dump());
      return it->get<double>();
    };
    auto word = [&](const char* a, const char* b) -> bool {
      if (!it->is_string() || (it->get<std::string>() != a && it->get<std::string>() != b))
        bad(k, std::string("must be \"") + a + "\" or \"" + b + "\", got " + it->dump());
      return it->get<std::string>() == a;
    };
    if (k == "voxel") o.voxel = num();
    else if (k == "crop") o.crop = num();
    else if (k == "cell") o.cell = num();
    else if (k == "range") o.range = num();
    else if (k == "min_z") o.min_z = num();
    else if (k == "anchor") o.anchor = word("min_bound", "origin") ? VoxelAnchor::min_bound : VoxelAnchor::origin;
    else if (k == "index") o.index = word("truncate", "floor") ? CellIndex::truncate : CellIndex::floor;
    else if (k == "max_count") {
      if (!it->is_number_integer()) bad(k, "must be an integer, got " + it->dump());
      o.max_count = it->get<int>();
    } else if (k == "drop_singletons") {
      if (!it->is_boolean()) bad(k, "must be true or false, got " + it->dump());
      o.drop_singletons = it->get<bool>();
    } else {
      bad(k, "is unknown (voxel, anchor, crop, min_z, cell, range, index, max_count, drop_singletons)");
    }
  }
  try {
    o.validate();
  } catch (const ValueError& e) {
    fail<IoError>(source, ": ", e.what());
  }
  return o;
}

namespace detail {

/// Voxel means of the points (x, y, z columns of an [N, F >= 3] cloud), one per occupied voxel.
inline std::vector<double> voxel_means(const std::vector<double>& xyz, const BevRasterOptions& o) {
  const std::size_t n = xyz.size() / 3;
  if (o.voxel <= 0 || n == 0) return xyz;
  double lo[3] = {0, 0, 0};
  if (o.anchor == VoxelAnchor::min_bound) {
    for (int d = 0; d < 3; ++d) lo[d] = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < n; ++i)
      for (int d = 0; d < 3; ++d) lo[d] = std::min(lo[d], xyz[3 * i + d]);
    for (int d = 0; d < 3; ++d) lo[d] -= 0.5 * o.voxel;
  }
  // voxel keys: 21 bits per axis (the crop keeps |coordinates| < crop, checked by the caller)
  std::vector<std::pair<std::uint64_t, std::uint32_t>> keys(n);
  for (std::size_t i = 0; i < n; ++i) {
    std::uint64_t k = 0;
    for (int d = 0; d < 3; ++d) {
      const auto v = static_cast<std::int64_t>(std::floor((xyz[3 * i + d] - lo[d]) / o.voxel)) + (1 << 20);
      k = (k << 21) | static_cast<std::uint64_t>(v & ((1 << 21) - 1));
    }
    keys[i] = {k, static_cast<std::uint32_t>(i)};
  }
  std::sort(keys.begin(), keys.end());
  std::vector<double> out;
  for (std::size_t b = 0; b < n;) {
    std::size_t e = b;
    double s[3] = {0, 0, 0};
    for (; e < n && keys[e].first == keys[b].first; ++e)
      for (int d = 0; d < 3; ++d) s[d] += xyz[3 * keys[e].second + d];
    for (int d = 0; d < 3; ++d) out.push_back(s[d] / static_cast<double>(e - b));
    b = e;
  }
  return out;
}

}  // namespace detail

/// cloud [N, 3] or [N, 4] (x, y, z[, reflectance, ignored]) -> 1-channel BEV image (side x side).
/// Errors: an empty cloud, a non-finite coordinate, a shape other than [N, 3 | 4].
/// A cloud with no point left after the crop and min_z gives an all-zero image.
inline Image8 rasterise_bev(const Tensor<float>& cloud, const BevRasterOptions& o = {}) {
  o.validate();
  MSSPLACE_CHECK(cloud.rank() == 2 && (cloud.dim(1) == 3 || cloud.dim(1) == 4), ShapeError,
                 "rasterise_bev: cloud has shape ", cloud.shape().str(), ", expected [N, 3] or [N, 4] (x, y, z[, r])");
  const index_t n = cloud.dim(0), F = cloud.dim(1);
  MSSPLACE_CHECK(n > 0, ValueError, "rasterise_bev: the cloud is empty (no points)");
  std::vector<double> xyz;
  xyz.reserve(static_cast<std::size_t>(n) * 3);
  for (index_t i = 0; i < n; ++i) {
    const float* p = cloud.data() + i * F;
    MSSPLACE_CHECK(std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]), ValueError,
                   "rasterise_bev: point ", i, " is not finite (", p[0], ", ", p[1], ", ", p[2], ")");
    if (std::abs(p[0]) < o.crop && std::abs(p[1]) < o.crop && std::abs(p[2]) < o.crop)
      for (int d = 0; d < 3; ++d) xyz.push_back(p[d]);
  }
  const std::vector<double> pts = detail::voxel_means(xyz, o);
  const int side = o.side(), h = side / 2;
  std::vector<int> count(static_cast<std::size_t>(side) * side, 0);
  auto cell_of = [&](double v) {
    const double q = v / o.cell;
    return static_cast<long long>(o.index == CellIndex::truncate ? std::trunc(q) : std::floor(q));
  };
  for (std::size_t i = 0; i < pts.size() / 3; ++i) {
    if (!(pts[3 * i + 2] > o.min_z)) continue;
    const long long row = h - cell_of(pts[3 * i]), col = h - cell_of(pts[3 * i + 1]);
    if (row < 0 || col < 0 || row >= side || col >= side) continue;
    int& c = count[static_cast<std::size_t>(row * side + col)];
    if (c < o.max_count) ++c;
  }
  int top = 0;
  for (int& c : count) {
    if (o.drop_singletons && c <= 1) c = 0;
    top = std::max(top, c);
  }
  Image8 img(side, side, 1);
  if (top == 0) return img;
  for (std::size_t i = 0; i < count.size(); ++i)
    img.pixels[i] = static_cast<std::uint8_t>(
        std::nearbyint(static_cast<double>(count[i] * 10) / static_cast<double>(top * 10) * 255.0));
  return img;
}

/// Scan files (one cloud format) -> their BEV images, in parallel and in order. An error
/// names the file: read_cloud's IoError (a truncated, empty or missing file, a non-finite
/// value). What it returns passes rasterise_bev's own checks ([N, 3 | 4], not empty, finite),
/// so the reader's errors are the only ones. The first failing file in order is reported.
inline std::vector<Image8> rasterise_scans(const std::vector<std::string>& files, CloudFormat fmt,
                                           const BevRasterOptions& o = {}) {
  o.validate();
  std::vector<Image8> out(files.size());
  std::vector<std::exception_ptr> errors(files.size());
  parallel_for(0, static_cast<std::int64_t>(files.size()), [&](std::int64_t i) {
    const auto k = static_cast<std::size_t>(i);
    try {
      out[k] = rasterise_bev(read_cloud(files[k], fmt), o);
    } catch (...) {
      errors[k] = std::current_exception();  // kept as thrown: the reader's message names the file
    }
  }, 4);
  for (const auto& e : errors)
    if (e) std::rethrow_exception(e);
  return out;
}

}  // namespace mssplace::data
