// JSON metadata and configuration: the safetensors JSON header (tensor
// entries, "__metadata__") given as plain JSON text, with the data section after
// the first NUL byte, and the metadata-driven TF-IDF+PCA model configuration
// (format, version, n_samples). Uses tests/fuzz/fuzz_json.dict.
// The run-config JSON (io/run_config.hpp) has its own harness, fuzz_run_config.
#include <mssplace/io/safetensors.hpp>
#include <mssplace/text/tfidf_pca.hpp>

#include "fuzz_support.hpp"

using namespace mssplace;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string in = fuzz::bytes(data, size);
  const std::size_t nul = std::min(in.find('\0'), in.size());
  const std::string header = in.substr(0, nul), body = nul < in.size() ? in.substr(nul + 1) : std::string();
  std::string file(8, '\0');
  for (int i = 0; i < 8; ++i) file[static_cast<std::size_t>(i)] = static_cast<char>((header.size() >> (8 * i)) & 0xff);
  file += header + body;
  io::SafeTensors st;
  if (!fuzz::accepted([&] { st = io::SafeTensors::parse(file, "fuzz.safetensors"); })) return 0;
  std::size_t total = 0;
  for (const auto& [k, e] : st.tensors) total += e.bytes.size();
  FUZZ_ASSERT(total == body.size());
  fuzz::accepted([&] { (void)text::TfidfPca::from_safetensors(st); });
  return 0;
}
