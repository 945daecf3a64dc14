#pragma once
// Shared helpers of the fusion tests: golden inputs and a gradient check of a fusion.
#include <mssplace/autograd/gradcheck.hpp>
#include <string>
#include <vector>

#include "support/testing.hpp"

namespace fusion_test {
using namespace mssplace;

inline std::vector<Tensor<double>> inputs(const io::SafeTensors& g, const std::string& prefix, int n) {
  std::vector<Tensor<double>> v;
  for (int k = 0; k < n; ++k) v.push_back(g.get<double>(prefix + "." + std::to_string(k)));
  return v;
}

/// Forward in double against the golden output, then finite differences (inputs and params).
template <class F>
void check(F& fusion, const std::vector<Tensor<double>>& xs, const Tensor<double>& want,
           std::vector<Param<double>*> params = {}) {
  Context<double> ctx(Mode::eval);
  std::vector<Var<double>> vs;
  for (const auto& x : xs) vs.push_back(ctx.input(x));
  auto y = fusion.forward(ctx, vs);
  REQUIRE(y.shape() == want.shape());
  CHECK(testing::max_rel_diff(y.value(), want, 1e-12) < 1e-10);
  auto r = gradcheck([&](Context<double>& c, const std::vector<Var<double>>& v) { return fusion.forward(c, v); }, xs,
                     params);
  CHECK_MESSAGE(r.ok, r.report);
}
}  // namespace fusion_test
