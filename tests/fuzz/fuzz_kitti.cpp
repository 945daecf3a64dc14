// KITTI odometry text files (data/kitti.hpp): poses.txt, calib.txt, times.txt.
// The first byte picks the file; accepted poses and calibrations must give
// finite LiDAR poses (a singular Tr is rejected, never turned into NaN).
#include <mssplace/data/kitti.hpp>

#include "fuzz_support.hpp"

using namespace mssplace;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const std::string text = fuzz::bytes(data + 1, size - 1);
  switch (data[0] % 3) {
    case 0: {
      std::vector<data::Pose> p;
      if (!fuzz::accepted([&] { p = data::parse_kitti_poses(text, "poses.txt"); })) return 0;
      FUZZ_ASSERT(!p.empty());
      for (const auto& m : p) FUZZ_ASSERT(m.allFinite());
      break;
    }
    case 1: {
      std::map<std::string, data::Pose> c;
      if (!fuzz::accepted([&] { c = data::parse_kitti_calib(text, "calib.txt"); })) return 0;
      FUZZ_ASSERT(c.count("Tr"));
      std::vector<data::Pose> lp;
      if (!fuzz::accepted([&] { lp = data::kitti_lidar_poses({data::Pose::Identity()}, c.at("Tr")); })) return 0;
      FUZZ_ASSERT(lp.size() == 1 && lp[0].allFinite());
      break;
    }
    default: {
      std::vector<double> t;
      if (!fuzz::accepted([&] { t = data::parse_kitti_times(text, "times.txt"); })) return 0;
      for (std::size_t i = 0; i < t.size(); ++i) FUZZ_ASSERT(std::isfinite(t[i]) && (i == 0 || t[i] > t[i - 1]));
    }
  }
  return 0;
}
