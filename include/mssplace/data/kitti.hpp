#pragma once
// KITTI odometry (a common extra for LiDAR place recognition):
//   <seq>/velodyne/<%06d>.bin   float32 x,y,z,reflectance, metres, sensor frame (x fwd, y left, z up)
//   <seq>/calib.txt             "P0: 12 numbers" .. "P3:", "Tr: 12 numbers" (velodyne -> camera 0)
//   <seq>/times.txt             seconds since start, one per frame
//   poses/<seq>.txt (or poses.txt)  12 numbers per line: 3x4 [R|t] of camera 0 in the frame-0 camera frame
// LiDAR poses: T_velo_i = Tr^-1 * P_i * Tr (so frame 0 is the identity). Place
// positions are (x, y) of the LiDAR pose translation ("northing", "easting" in
// PlaceSample terms, metric like NCLT).
#include <Eigen/Core>
#include <Eigen/LU>
#include <cstdio>
#include <filesystem>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "mssplace/core/error.hpp"
#include "mssplace/core/geo.hpp"
#include "mssplace/data/cloud_io.hpp"
#include "mssplace/data/sample.hpp"

namespace mssplace::data {

using Pose = Eigen::Matrix4d;

namespace detail {
inline std::vector<double> parse_numbers(const std::string& line, const std::string& path, std::size_t lineno) {
  std::vector<double> v;
  std::istringstream is(line);
  std::string tok;
  while (is >> tok) {
    char* end = nullptr;
    const double d = std::strtod(tok.c_str(), &end);
    MSSPLACE_CHECK(end && *end == '\0' && std::isfinite(d), IoError, path, ": line ", lineno, ": '", tok,
                   "' is not a finite number");
    v.push_back(d);
  }
  return v;
}
inline Pose pose_from12(const std::vector<double>& v, std::size_t off = 0) {
  Pose p = Pose::Identity();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) p(r, c) = v[off + static_cast<std::size_t>(r * 4 + c)];
  return p;
}
inline std::vector<std::string> lines_of_text(const std::string& text) {
  std::istringstream is(text);
  std::vector<std::string> out;
  std::string l;
  while (std::getline(is, l)) out.push_back(l);
  return out;
}
}  // namespace detail

/// One KITTI Velodyne scan: float32 [N, 4] (x, y, z, reflectance).
inline Tensor<float> read_kitti_scan(const std::string& path, CloudReadOptions o = {}) {
  return read_cloud(path, CloudFormat::f32_xyzr, o);
}

/// poses.txt text: one 3x4 row-major [R|t] per line (blank lines ignored); `path` names it in messages.
inline std::vector<Pose> parse_kitti_poses(const std::string& text, const std::string& path) {
  std::vector<Pose> out;
  const auto lines = detail::lines_of_text(text);
  for (std::size_t i = 0; i < lines.size(); ++i) {
    auto v = detail::parse_numbers(lines[i], path, i + 1);
    if (v.empty()) continue;
    MSSPLACE_CHECK(v.size() == 12, IoError, path, ": line ", i + 1, " has ", v.size(), " numbers, expected 12");
    out.push_back(detail::pose_from12(v));
  }
  MSSPLACE_CHECK(!out.empty(), IoError, path, ": no poses");
  return out;
}

inline std::vector<Pose> read_kitti_poses(const std::string& path) {
  return parse_kitti_poses(io::read_file(path), path);
}

/// calib.txt text: "NAME: 12 numbers" per line -> 4x4 matrices (P0..P3, Tr).
inline std::map<std::string, Pose> parse_kitti_calib(const std::string& text, const std::string& path) {
  std::map<std::string, Pose> out;
  const auto lines = detail::lines_of_text(text);
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const auto colon = lines[i].find(':');
    if (colon == std::string::npos) {
      MSSPLACE_CHECK(lines[i].find_first_not_of(" \t\r") == std::string::npos, IoError, path, ": line ", i + 1,
                     ": expected 'NAME: numbers'");
      continue;
    }
    const std::string name = lines[i].substr(0, colon);
    auto v = detail::parse_numbers(lines[i].substr(colon + 1), path, i + 1);
    MSSPLACE_CHECK(v.size() == 12, IoError, path, ": line ", i + 1, " (", name, ") has ", v.size(),
                   " numbers, expected 12");
    out[name] = detail::pose_from12(v);
  }
  MSSPLACE_CHECK(out.count("Tr"), IoError, path, ": no 'Tr' (velodyne -> camera) line");
  return out;
}

inline std::map<std::string, Pose> read_kitti_calib(const std::string& path) {
  return parse_kitti_calib(io::read_file(path), path);
}

/// times.txt text: one time in seconds per line, strictly increasing (a repeated
/// or decreasing time is an error naming the line: two scans cannot share one).
inline std::vector<double> parse_kitti_times(const std::string& text, const std::string& path) {
  std::vector<double> out;
  const auto lines = detail::lines_of_text(text);
  for (std::size_t i = 0; i < lines.size(); ++i) {
    auto v = detail::parse_numbers(lines[i], path, i + 1);
    if (v.empty()) continue;
    MSSPLACE_CHECK(v.size() == 1, IoError, path, ": line ", i + 1, " has ", v.size(), " numbers, expected 1");
    MSSPLACE_CHECK(out.empty() || v[0] > out.back(), IoError, path, ": line ", i + 1, ": time ", v[0],
                   " is not after the previous one (", out.back(), "); duplicated or unordered timestamps");
    out.push_back(v[0]);
  }
  return out;
}
inline std::vector<double> read_kitti_times(const std::string& path) {
  return parse_kitti_times(io::read_file(path), path);
}

namespace detail {
/// inv = a^-1 by full-pivot LU; false when a is singular. A function template rather than
/// inline code, so that with MSSPLACE_PREBUILT the LU is compiled once in mssplace::prebuilt
/// (models/prebuilt.hpp) instead of in every translation unit.
template <class Matrix>
bool invert_full_piv(const Matrix& a, Matrix& inv) {
  const Eigen::FullPivLU<Matrix> lu(a);
  if (!lu.isInvertible()) return false;
  inv = lu.inverse();
  return true;
}
}  // namespace detail

/// Camera-0 poses -> LiDAR poses: Tr^-1 * P * Tr. A singular Tr, or values so
/// large that a product overflows, is an IoError naming `what` (never NaN poses).
inline std::vector<Pose> kitti_lidar_poses(const std::vector<Pose>& cam_poses, const Pose& tr,
                                           const std::string& what = "calib.txt") {
  Pose tr_inv;
  MSSPLACE_CHECK(tr.allFinite() && detail::invert_full_piv(tr, tr_inv), IoError, what,
                 ": 'Tr' (velodyne -> camera) is not invertible");
  MSSPLACE_CHECK(tr_inv.allFinite(), IoError, what, ": 'Tr' (velodyne -> camera) is not invertible");
  std::vector<Pose> out;
  out.reserve(cam_poses.size());
  for (const auto& p : cam_poses) {
    out.push_back(tr_inv * p * tr);
    MSSPLACE_CHECK(out.back().allFinite(), IoError, what, ": LiDAR pose ", out.size() - 1,
                   " overflows (non-finite) through 'Tr'; the pose or calibration values are out of range");
  }
  return out;
}

struct KittiOptions {
  std::string poses_path;         ///< default: <seq>/poses.txt, else <seq>/../../poses/<name>.txt
  double max_point_distance = 0;  ///< range filter in metres (0 = none)
  bool keep_reflectance = false;  ///< samples carry [N, 4] instead of [N, 3]
};

/// <root>/sequences/<seq> when it exists (the KITTI odometry download), else <root>/<seq>.
inline std::string kitti_sequence_dir(const std::string& root, const std::string& seq) {
  const std::string a = root + "/sequences/" + seq;
  return std::filesystem::is_directory(a) ? a : root + "/" + seq;
}

/// A KITTI odometry sequence as a place dataset (one row per scan that exists).
class KittiSequence {
 public:
  KittiSequence(std::string seq_dir, KittiOptions o = {}) : dir_(std::move(seq_dir)), opt_(std::move(o)) {
    namespace fs = std::filesystem;
    std::string pp = opt_.poses_path;
    if (pp.empty()) {
      pp = dir_ + "/poses.txt";
      if (!fs::exists(pp)) pp = (fs::path(dir_).parent_path().parent_path() / "poses" / (fs::path(dir_).filename().string() + ".txt")).string();
    }
    const auto calib = read_kitti_calib(dir_ + "/calib.txt");
    poses_ = kitti_lidar_poses(read_kitti_poses(pp), calib.at("Tr"), dir_ + "/calib.txt with " + pp);
    if (fs::exists(dir_ + "/times.txt")) {
      times_ = read_kitti_times(dir_ + "/times.txt");
      MSSPLACE_CHECK(times_.size() == poses_.size(), IoError, dir_, "/times.txt: ", times_.size(), " times but ",
                     poses_.size(), " poses in ", pp);
    }
  }
  index_t size() const { return static_cast<index_t>(poses_.size()); }
  const Pose& lidar_pose(index_t i) const { return poses_.at(static_cast<std::size_t>(i)); }
  const std::vector<double>& times() const { return times_; }
  std::string scan_path(index_t i) const {
    char name[32];
    std::snprintf(name, sizeof name, "%06lld.bin", static_cast<long long>(i));
    return dir_ + "/velodyne/" + name;
  }
  bool has_scan(index_t i) const { return std::filesystem::exists(scan_path(i)); }

  PlaceSample get(index_t i) const {
    CloudReadOptions co;
    co.max_point_distance = opt_.max_point_distance;
    Tensor<float> s = read_kitti_scan(scan_path(i), co);
    PlaceSample out;
    out.index = i;
    out.track = std::filesystem::path(dir_).filename().string();
    out.northing = lidar_pose(i)(0, 3);
    out.easting = lidar_pose(i)(1, 3);
    if (opt_.keep_reflectance) {
      out.cloud = s;
    } else {
      const index_t n = s.dim(0);
      out.cloud = Tensor<float>::empty({n, 3});
      for (index_t k = 0; k < n; ++k)
        for (int c = 0; c < 3; ++c) out.cloud[k * 3 + c] = s[k * 4 + c];
    }
    return out;
  }

 private:
  std::string dir_;
  KittiOptions opt_;
  std::vector<Pose> poses_;
  std::vector<double> times_;
};

/// Frame positions of a sequence: the LiDAR poses' x and y (metres), BEVPlace's places.
inline std::vector<Position> kitti_positions(const KittiSequence& s) {
  std::vector<Position> p;
  p.reserve(static_cast<std::size_t>(s.size()));
  for (index_t i = 0; i < s.size(); ++i) p.push_back({s.lidar_pose(i)(0, 3), s.lidar_pose(i)(1, 3)});
  return p;
}

}  // namespace mssplace::data
