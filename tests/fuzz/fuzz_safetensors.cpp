// safetensors: header length, JSON header, dtypes, shapes, offsets (layout), metadata;
// then every accepted file must survive serialize -> parse unchanged, and a
// TF-IDF+PCA model (a safetensors with metadata) must load or be rejected cleanly.
#include <mssplace/io/safetensors.hpp>
#include <mssplace/text/tfidf_pca.hpp>

#include "fuzz_support.hpp"

using namespace mssplace;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string file = fuzz::bytes(data, size);
  io::SafeTensors st;
  if (!fuzz::accepted([&] { st = io::SafeTensors::parse(file, "fuzz.safetensors"); })) return 0;
  for (const auto& [k, e] : st.tensors) {
    FUZZ_ASSERT(e.bytes.size() == static_cast<std::size_t>(e.numel()) * io::dtype_size(e.dtype));
    const auto v = e.values<double>();
    FUZZ_ASSERT(v.size() == static_cast<std::size_t>(e.numel()));
  }
  const auto again = io::SafeTensors::parse(st.serialize(), "round trip");
  FUZZ_ASSERT(again.tensors.size() == st.tensors.size() && again.metadata == st.metadata);
  for (const auto& [k, e] : st.tensors) {
    const auto& b = again.at(k);
    FUZZ_ASSERT(b.dtype == e.dtype && b.shape == e.shape && b.bytes == e.bytes);
  }
  fuzz::accepted([&] { (void)text::TfidfPca::from_safetensors(st); });
  return 0;
}
