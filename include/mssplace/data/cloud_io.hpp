#pragma once
// Raw little-endian point-cloud files (reference §5.1, §11.15):
//   Oxford / PointNetVLAD: float64 x,y,z    (24-byte records, 4096 points, in [-1, 1])
//   NCLT (OPR layout):     float32 x,y,z    (12-byte records, metres)
//   KITTI velodyne:        float32 x,y,z,r  (16-byte records, metres)
// Readers return float32 [N, fields]. A size that is not a whole number of
// records, an empty file, NaN/Inf coordinates and a cloud left empty by the
// range filter are errors naming the path.
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "mssplace/core/error.hpp"
#include "mssplace/core/tensor.hpp"
#include "mssplace/io/atomic_file.hpp"

namespace mssplace::data {

enum class CloudFormat { f64_xyz, f32_xyz, f32_xyzr };

inline int cloud_fields(CloudFormat f) { return f == CloudFormat::f32_xyzr ? 4 : 3; }
inline int cloud_record_bytes(CloudFormat f) { return f == CloudFormat::f64_xyz ? 24 : f == CloudFormat::f32_xyz ? 12 : 16; }
inline const char* cloud_format_name(CloudFormat f) {
  return f == CloudFormat::f64_xyz ? "float64 x,y,z" : f == CloudFormat::f32_xyz ? "float32 x,y,z" : "float32 x,y,z,r";
}

struct CloudReadOptions {
  /// Keep only points with Euclidean norm (x,y,z) strictly below this (<= 0: no filter; NCLT training uses 100 m).
  double max_point_distance = 0;
  /// If set, the file must hold exactly this many points (PointNetVLAD: 4096).
  index_t expected_points = 0;
};

/// Decodes raw bytes; `path` is used in messages.
inline Tensor<float> decode_cloud(const std::string& bytes, const std::string& path, CloudFormat fmt,
                                  CloudReadOptions o = {}) {
  const std::size_t rec = static_cast<std::size_t>(cloud_record_bytes(fmt));
  const int F = cloud_fields(fmt);
  MSSPLACE_CHECK(!bytes.empty(), IoError, path, ": empty point-cloud file");
  MSSPLACE_CHECK(bytes.size() % rec == 0, IoError, path, ": size ", bytes.size(), " bytes is not a multiple of ", rec,
                 " (", cloud_format_name(fmt), " records)");
  const index_t n = static_cast<index_t>(bytes.size() / rec);
  MSSPLACE_CHECK(o.expected_points <= 0 || n == o.expected_points, IoError, path, ": ", n, " points, expected ",
                 o.expected_points);
  std::vector<float> vals(static_cast<std::size_t>(n) * F);
  if (fmt == CloudFormat::f64_xyz) {
    for (std::size_t i = 0; i < vals.size(); ++i) {
      double d;
      std::memcpy(&d, bytes.data() + i * 8, 8);
      vals[i] = static_cast<float>(d);
    }
  } else {
    std::memcpy(vals.data(), bytes.data(), vals.size() * 4);
  }
  for (index_t i = 0; i < n; ++i)
    for (int f = 0; f < F; ++f)
      MSSPLACE_CHECK(std::isfinite(vals[static_cast<std::size_t>(i * F + f)]), IoError, path, ": point ", i,
                     " has a non-finite value (NaN/Inf) in field ", f);
  if (o.max_point_distance > 0) {
    const double r2 = o.max_point_distance * o.max_point_distance;
    std::size_t keep = 0;
    for (index_t i = 0; i < n; ++i) {
      const float* p = &vals[static_cast<std::size_t>(i * F)];
      const double d2 = double(p[0]) * p[0] + double(p[1]) * p[1] + double(p[2]) * p[2];
      if (d2 < r2) {
        std::memmove(&vals[keep * F], p, sizeof(float) * F);
        ++keep;
      }
    }
    vals.resize(keep * F);
    MSSPLACE_CHECK(keep > 0, IoError, path, ": none of its ", n, " points lies within max_point_distance ",
                   o.max_point_distance, " (an empty cloud cannot be a place sample)");
  }
  const index_t kept = static_cast<index_t>(vals.size() / F);
  auto t = Tensor<float>::empty({kept, F});
  if (!vals.empty()) std::memcpy(t.data(), vals.data(), vals.size() * sizeof(float));
  return t;
}

inline Tensor<float> read_cloud(const std::string& path, CloudFormat fmt, CloudReadOptions o = {}) {
  return decode_cloud(io::read_file(path), path, fmt, o);
}

/// Raw float64 x,y,z bytes of an [N, 3] cloud (the Oxford / PointNetVLAD file format).
inline std::string encode_cloud_f64(const std::vector<double>& xyz) {
  MSSPLACE_CHECK(xyz.size() % 3 == 0, ValueError, "encode_cloud_f64: ", xyz.size(), " values is not N x 3");
  std::string out(xyz.size() * 8, '\0');
  std::memcpy(out.data(), xyz.data(), out.size());
  return out;
}
/// Raw float32 bytes (NCLT: 3 fields, KITTI: 4 fields).
inline std::string encode_cloud_f32(const std::vector<float>& vals) {
  std::string out(vals.size() * 4, '\0');
  std::memcpy(out.data(), vals.data(), out.size());
  return out;
}

}  // namespace mssplace::data
