// NumPy .npy: magic, version, header length, the dict literal (descr,
// fortran_order, shape), data size; accepted arrays round-trip through serialize_npy.
#include <mssplace/io/npy.hpp>

#include "fuzz_support.hpp"

using namespace mssplace;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  io::TensorEntry e;
  if (!fuzz::accepted([&] { e = io::parse_npy(fuzz::bytes(data, size), "fuzz.npy"); })) return 0;
  FUZZ_ASSERT(e.bytes.size() == static_cast<std::size_t>(e.numel()) * io::dtype_size(e.dtype));
  const auto t = e.tensor<double>();
  const auto back = io::parse_npy(io::serialize_npy(t), "round trip");
  FUZZ_ASSERT(back.shape == e.shape && back.dtype == io::DType::F64);
  return 0;
}
