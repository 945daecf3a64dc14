// Every point-cloud file format of data/cloud_io.hpp (Oxford float64 xyz, NCLT
// float32 xyz, KITTI float32 xyzr), with and without the range filter and the
// expected point count. The first byte picks the format and options.
#include <mssplace/data/cloud_io.hpp>

#include "fuzz_support.hpp"

using namespace mssplace;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const std::uint8_t sel = data[0];
  const auto fmt = static_cast<data::CloudFormat>(sel % 3);
  data::CloudReadOptions o;
  if (sel & 4) o.max_point_distance = 1.0 + (sel >> 4);
  if (sel & 8) o.expected_points = 4;
  const std::string b = fuzz::bytes(data + 1, size - 1);
  Tensor<float> c;
  if (!fuzz::accepted([&] { c = data::decode_cloud(b, "fuzz.bin", fmt, o); })) return 0;
  const index_t n = static_cast<index_t>(b.size()) / data::cloud_record_bytes(fmt);
  FUZZ_ASSERT(c.rank() == 2 && c.dim(1) == data::cloud_fields(fmt) && c.dim(0) <= n);
  FUZZ_ASSERT(o.max_point_distance > 0 || c.dim(0) == n);
  for (index_t i = 0; i < c.numel(); ++i) FUZZ_ASSERT(std::isfinite(c[i]));
  return 0;
}
