#pragma once
// Deterministic MinkLoc3Dv2 parameters of tools/golden/minkloc3d_ref.py (det_values /
// det_param, bit for bit): shared by tests/models/minkloc3d.test.cpp and
// tests/app/infer/cloud.test.cpp.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <mssplace/contracts/layer.hpp>
#include <string>
#include <vector>

namespace testing {
inline std::vector<double> det_values(const std::string& name, mssplace::index_t n) {
  std::uint32_t h = 2166136261u;
  for (unsigned char ch : name) h = (h ^ ch) * 16777619u;
  std::vector<double> v(static_cast<std::size_t>(n));
  for (mssplace::index_t i = 0; i < n; ++i) {
    std::uint64_t x = (std::uint64_t(h) ^ ((std::uint64_t(i) * 0x9E3779B1ull) & 0xFFFFFFFFull)) & 0xFFFFFFFFull;
    x ^= x >> 16;
    x = (x * 0x85EBCA6Bull) & 0xFFFFFFFFull;
    x ^= x >> 13;
    x = (x * 0xC2B2AE35ull) & 0xFFFFFFFFull;
    x ^= x >> 16;
    v[static_cast<std::size_t>(i)] = double(x) / 4294967296.0 - 0.5;
  }
  return v;
}
inline bool ends_with(const std::string& s, const std::string& e) {
  return s.size() >= e.size() && s.compare(s.size() - e.size(), e.size(), e) == 0;
}
template <class M>
void set_det_params(M& model) {
  auto set = [](std::string_view nv, auto& p) {
    const std::string name(nv);
    const auto& sh = p.value.shape();
    const auto u = det_values(name, sh.numel());
    for (mssplace::index_t i = 0; i < sh.numel(); ++i) {
      const double x = u[static_cast<std::size_t>(i)];
      double v;
      if (ends_with(name, "kernel")) {
        const double fan = sh.rank() == 3 ? double(sh[0] * sh[1]) : double(sh[0]);
        v = x * 2 * 1.7 / std::sqrt(fan);
      } else if (ends_with(name, "bn.weight")) v = 1.0 + 0.4 * x;
      else if (ends_with(name, "bn.bias")) v = 0.2 * x;
      else if (ends_with(name, "running_mean")) v = 0.2 * x;
      else if (ends_with(name, "running_var")) v = 1.0 + x;
      else if (ends_with(name, "eca.conv.weight")) v = x;
      else if (name == "head.p") v = 2.5 + x;
      else FAIL("unexpected parameter " << name);
      p.value[i] = static_cast<float>(v);
    }
  };
  mssplace::visit_parameters(model, set);
}
}  // namespace testing
