#pragma once
// The image/semantic branch weights of tools/golden/image_branch.py, bit for bit: every
// tensor is a hash of its state-dict name (too big to check in, cheap to rebuild). Used by
// tests/models (in-process parity) and tests/apps (`mssplace infer` end to end).
#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <mssplace/io/safetensors.hpp>
#include <nlohmann/json.hpp>
#include <string>

namespace testing {

inline std::uint64_t fnv1a64(const std::string& s) {
  std::uint64_t h = 0xCBF29CE484222325ull;
  for (unsigned char c : s) {
    h ^= c;
    h *= 0x100000001B3ull;
  }
  return h;
}
inline std::uint64_t splitmix64(std::uint64_t z) {
  z += 0x9E3779B97F4A7C15ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}
inline mssplace::Tensor<float> hash_values(const std::string& name, const mssplace::Shape& s) {
  const std::string leaf = name.substr(name.rfind('.') + 1);
  double off = 0, sc = 0;
  if (name == "head.p") {
    off = 3.0, sc = 0.25;
  } else if (s.rank() == 4) {
    sc = std::sqrt(6.0 / double(s[1] * s[2] * s[3]));
  } else if (leaf == "bias" && name.find("fh_conv1x1") != std::string::npos) {
    sc = 0.05;
  } else if (leaf == "weight") {
    off = 1.0, sc = 0.25;
  } else if (leaf == "bias" || leaf == "running_mean") {
    sc = 0.1;
  } else if (leaf == "running_var") {
    off = 1.0, sc = 0.5;
  } else {
    FAIL("no recipe for ", name);
  }
  mssplace::Tensor<float> t = mssplace::Tensor<float>::empty(s);
  const std::uint64_t h = fnv1a64(name);
  for (mssplace::index_t i = 0; i < t.numel(); ++i) {
    const double u = double(splitmix64(h + std::uint64_t(i)) >> 11) * 0x1.0p-53;
    const double two_u_m1 = 2.0 * u - 1.0;
    const double scaled = sc * two_u_m1;
    t[i] = static_cast<float>(off + scaled);
  }
  return t;
}
/// The reference state dict in OPR names, from the key list PyTorch wrote into the golden file.
inline mssplace::io::SafeTensors hashed_weights(const mssplace::io::SafeTensors& golden, const std::string& kind) {
  mssplace::io::SafeTensors st;
  for (const auto& kv : nlohmann::json::parse(golden.metadata.at(kind + "_keys"))) {
    const std::string name = kv[0];
    mssplace::Shape s;
    for (const auto& d : kv[1]) s.push_back(d.get<mssplace::index_t>());
    if (name.find("num_batches_tracked") != std::string::npos) {
      st.put<std::int64_t>(name, s, {0});  // PyTorch's I64 scalar: ignored on load
      continue;
    }
    st.put(name, hash_values(name, s));
  }
  return st;
}

}  // namespace testing
