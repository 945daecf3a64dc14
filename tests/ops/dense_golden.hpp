#pragma once
// Shared by the dense-op tests: run one case of tests/golden/dense_ops.safetensors
// (written by tools/golden/dense_ops.py) in float32 and compare the forward
// outputs and the input gradients for the stored upstream gradients with PyTorch.
#include <doctest/doctest.h>

#include <functional>
#include <mssplace/autograd/gradcheck.hpp>
#include <mssplace/ops/elementwise.hpp>
#include <string>
#include <vector>

#include "support/testing.hpp"

namespace testing {

/// Worst of |a - b| / (atol + rtol |b|) over all elements (<= 1 means allclose).
template <class A, class B>
double allclose_ratio(const A& a, const B& b, double rtol = 1e-5, double atol = 1e-6) {
  REQUIRE(a.shape() == b.shape());
  double worst = 0;
  for (mssplace::index_t i = 0; i < a.numel(); ++i)
    worst = std::max(worst, std::abs(double(a[i]) - double(b[i])) / (atol + rtol * std::abs(double(b[i]))));
  return worst;
}

using FloatVars = std::vector<mssplace::Var<float>>;

/// Loads "<name>.in<k>" (n_in inputs) plus the named extra leaves (e.g. "p"), calls f(inputs, extras)
/// and checks out<k> and gin<k> (and g<extra>) against the golden file.
inline void check_dense_golden(const std::string& name, int n_in,
                               const std::function<FloatVars(const FloatVars&, const FloatVars&)>& f,
                               const std::vector<std::string>& extras = {}, double rtol = 1e-5,
                               double atol = 1e-6) {
  using namespace mssplace;
  static const io::SafeTensors st = golden("dense_ops");
  INFO("golden case ", name);
  Context<float> ctx(Mode::train);
  FloatVars ins, ex;
  for (int k = 0; k < n_in; ++k) ins.push_back(ctx.input(st.get<float>(name + ".in" + std::to_string(k)), true));
  for (const auto& e : extras) ex.push_back(ctx.input(st.get<float>(name + "." + e), true));
  FloatVars outs = f(ins, ex);
  std::vector<Var<float>> terms;
  for (std::size_t k = 0; k < outs.size(); ++k) {
    const auto want = st.get<float>(name + ".out" + std::to_string(k));
    CHECK_MESSAGE(allclose_ratio(outs[k].value(), want, rtol, atol) <= 1.0, "output ", k);
    terms.push_back(ops::sum_all(ops::mul(outs[k], ctx.input(st.get<float>(name + ".gout" + std::to_string(k))))));
  }
  ctx.backward(ops::sum(terms));
  for (int k = 0; k < n_in; ++k) {
    const auto want = st.get<float>(name + ".gin" + std::to_string(k));
    CHECK_MESSAGE(allclose_ratio(ins[static_cast<std::size_t>(k)].grad(), want, rtol, atol) <= 1.0,
                  "gradient of input ", k);
  }
  for (std::size_t k = 0; k < extras.size(); ++k) {
    const auto want = st.get<float>(name + ".g" + extras[k]);
    CHECK_MESSAGE(allclose_ratio(ex[k].grad(), want, rtol, atol) <= 1.0, "gradient of ", extras[k]);
  }
}

/// gradcheck wrapper: asserts ok and reports.
template <class F>
void expect_gradcheck(F&& f, std::vector<mssplace::Tensor<double>> inputs, mssplace::GradcheckOptions opt = {}) {
  auto r = mssplace::gradcheck(
      [&](mssplace::Context<double>&, const std::vector<mssplace::Var<double>>& v) { return f(v); },
      std::move(inputs), {}, opt);
  CHECK_MESSAGE(r.ok, r.report);
  CHECK(r.checked > 0);
}

}  // namespace testing
