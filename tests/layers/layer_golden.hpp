#pragma once
// Runs a layer (T = double) against a case of tests/golden/layers.safetensors
// (tools/golden/layers.py): copies the torch weights in by state-dict name,
// checks the names match both ways, runs forward, backward seeded with R, and
// compares output, input gradient, parameter gradients and updated buffers.
#include <doctest/doctest.h>

#include <mssplace/autograd/context.hpp>
#include <mssplace/autograd/param.hpp>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "support/testing.hpp"

namespace testing {

inline const mssplace::io::SafeTensors& layer_golden() {
  static const mssplace::io::SafeTensors g = golden("layers");
  return g;
}

/// Newline-separated torch state_dict keys stored in the golden metadata.
inline std::vector<std::string> golden_keys(const std::string& module) {
  const auto& meta = layer_golden().metadata;
  auto it = meta.find("keys:" + module);
  REQUIRE_MESSAGE(it != meta.end(), "golden metadata keys:" << module << " missing; rerun tools/golden/layers.py");
  std::vector<std::string> keys;
  std::istringstream is(it->second);
  for (std::string line; std::getline(is, line);) keys.push_back(line);
  return keys;
}

template <class L>
std::vector<std::string> state_dict_keys(L& layer) {
  std::vector<std::string> keys;
  auto collect = [&](std::string_view name, auto&) { keys.emplace_back(name); };
  mssplace::visit_parameters(layer, collect);
  return keys;
}

/// Worst |a - b| / (1 + |b|).
inline double max_diff(const mssplace::Tensor<double>& a, const mssplace::Tensor<double>& b) {
  REQUIRE(a.shape() == b.shape());
  double w = 0;
  for (mssplace::index_t i = 0; i < a.numel(); ++i) w = std::max(w, std::abs(a[i] - b[i]) / (1 + std::abs(b[i])));
  return w;
}

template <class L>
void check_layer_case(L& layer, const std::string& name, mssplace::Mode mode, double tol = 1e-10,
                      const mssplace::io::SafeTensors& g = layer_golden()) {
  using namespace mssplace;
  const std::string pre = name + ":";
  // weights and buffers by name, both directions
  std::set<std::string> golden_params;
  for (const auto& [k, e] : g.tensors)
    if (k.rfind(pre + "p:", 0) == 0) golden_params.insert(k.substr(pre.size() + 2));
  std::set<std::string> ours;
  for (auto& [k, p] : named_parameters<double>(layer)) {
    ours.insert(k);
    REQUIRE_MESSAGE(g.contains(pre + "p:" + k), name << ": torch has no state-dict entry " << k);
    Tensor<double> t = g.get<double>(pre + "p:" + k);
    // tools/golden/st.py stores 0-d tensors (num_batches_tracked) as [1].
    if (p->value.rank() == 0 && t.numel() == 1) t = t.reshape(Shape{});
    REQUIRE_MESSAGE(t.shape() == p->value.shape(), name << ": " << k << " is " << p->value.shape() << ", torch "
                                                        << t.shape());
    p->value = t;
    p->zero_grad();
  }
  CHECK_MESSAGE(ours == golden_params, name << ": state-dict names differ from torch's");

  Context<double> ctx(mode);
  auto x = ctx.input(g.get<double>(pre + "x"), true);
  auto y = layer.forward(ctx, x);
  CHECK_MESSAGE(max_diff(y.value(), g.get<double>(pre + "y")) < tol, name << ": forward differs");
  ctx.backward(y, g.get<double>(pre + "R"));
  CHECK_MESSAGE(max_diff(x.grad(), g.get<double>(pre + "dx")) < tol, name << ": input gradient differs");
  for (auto& [k, p] : named_parameters<double>(layer)) {
    if (p->trainable) {
      REQUIRE(g.contains(pre + "g:" + k));
      CHECK_MESSAGE(max_diff(p->grad, g.get<double>(pre + "g:" + k)) < tol, name << ": gradient of " << k
                                                                                << " differs");
    } else {
      REQUIRE(g.contains(pre + "b:" + k));
      Tensor<double> b = g.get<double>(pre + "b:" + k);
      if (p->value.rank() == 0 && b.numel() == 1) b = b.reshape(Shape{});
      CHECK_MESSAGE(max_diff(p->value, b) < tol, name << ": buffer " << k
                                                                                 << " after forward differs");
    }
  }
}

/// Checks every value of t lies in [lo, hi] and that it is not constant.
template <class T>
void check_uniform_init(const mssplace::Tensor<T>& t, double bound) {
  double lo = 1e300, hi = -1e300, mean = 0;
  for (mssplace::index_t i = 0; i < t.numel(); ++i) {
    lo = std::min(lo, double(t[i]));
    hi = std::max(hi, double(t[i]));
    mean += double(t[i]);
  }
  mean /= double(t.numel());
  CHECK(lo >= -bound);
  CHECK(hi <= bound);
  CHECK(hi - lo > bound);  // spread over most of the range
  CHECK(std::abs(mean) < 0.2 * bound);
}

}  // namespace testing
