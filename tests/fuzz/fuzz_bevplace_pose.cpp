// BEVPlace's pose.txt (data/kitti_bev.hpp, parse_bevplace_poses): accepted text gives
// one finite position per pose line.
#include <mssplace/data/kitti_bev.hpp>

#include "fuzz_support.hpp"

using namespace mssplace;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text = fuzz::bytes(data, size);
  std::vector<Position> p;
  if (!fuzz::accepted([&] { p = data::parse_bevplace_poses(text, "pose.txt"); })) return 0;
  FUZZ_ASSERT(!p.empty());
  for (const auto& q : p) FUZZ_ASSERT(std::isfinite(q.northing) && std::isfinite(q.easting));
  return 0;
}
