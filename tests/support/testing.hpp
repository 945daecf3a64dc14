#pragma once
// Shared test helpers: seeded random tensors, golden-file access, closeness.
#include <doctest/doctest.h>

#include <filesystem>
#include <mssplace/core/rng.hpp>
#include <mssplace/core/tensor.hpp>
#include <mssplace/io/safetensors.hpp>
#include <string>

namespace testing {

/// Uniform in [lo, hi), seeded.
inline mssplace::Tensor<double> random_tensor(const mssplace::Shape& s, std::uint64_t seed, double lo = -1,
                                              double hi = 1) {
  mssplace::Rng rng(seed);
  auto t = mssplace::Tensor<double>::empty(s);
  for (mssplace::index_t i = 0; i < t.numel(); ++i) t[i] = rng.uniform(lo, hi);
  return t;
}
inline mssplace::Tensor<float> random_tensor_f(const mssplace::Shape& s, std::uint64_t seed, double lo = -1,
                                               double hi = 1) {
  return random_tensor(s, seed, lo, hi).cast<float>();
}

/// Loads tests/golden/<name>.safetensors (written by tools/golden/*.py).
inline mssplace::io::SafeTensors golden(const std::string& name) {
  return mssplace::io::SafeTensors::load(std::string(MSSPLACE_GOLDEN_DIR) + "/" + name + ".safetensors");
}

/// Path into ../shared/data, or empty when that folder is absent.
inline std::string shared_data(const std::string& rel) {
  std::filesystem::path p = std::filesystem::path(MSSPLACE_SHARED_DATA_DIR) / rel;
  return std::filesystem::exists(p) ? p.string() : std::string();
}

/// max |a - b| / (atol/rtol + |b|) style check; returns the worst relative error.
template <class A, class B>
double max_rel_diff(const A& a, const B& b, double atol = 1e-6) {
  REQUIRE(a.numel() == b.numel());
  double worst = 0;
  for (mssplace::index_t i = 0; i < a.numel(); ++i) {
    const double d = std::abs(double(a[i]) - double(b[i])) / (atol + std::abs(double(b[i])));
    worst = std::max(worst, d);
  }
  return worst;
}

/// max |a - b| / max |b|: for sums whose order differs (threads, bins), where an
/// element that nearly cancels has no meaningful elementwise relative error.
template <class A, class B>
double max_scaled_diff(const A& a, const B& b) {
  REQUIRE(a.numel() == b.numel());
  double worst = 0, scale = 0;
  for (mssplace::index_t i = 0; i < a.numel(); ++i) {
    worst = std::max(worst, std::abs(double(a[i]) - double(b[i])));
    scale = std::max(scale, std::abs(double(b[i])));
  }
  return scale > 0 ? worst / scale : worst;
}

}  // namespace testing
