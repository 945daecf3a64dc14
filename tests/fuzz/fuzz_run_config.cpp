// The run configuration stored with the weights (io/run_config.hpp, metadata
// "mssplace.config"): accepted JSON validates and survives a round trip unchanged.
#include <mssplace/io/run_config.hpp>

#include "fuzz_support.hpp"

using namespace mssplace;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text = fuzz::bytes(data, size);
  io::RunConfig c;
  if (!fuzz::accepted([&] { c = io::RunConfig::parse(text, "fuzz.safetensors"); })) return 0;
  const std::string once = c.to_json().dump();
  io::RunConfig again;
  FUZZ_ASSERT(fuzz::accepted([&] { again = io::RunConfig::parse(once, "round-trip"); }));
  FUZZ_ASSERT(again.to_json().dump() == once);
  return 0;
}
