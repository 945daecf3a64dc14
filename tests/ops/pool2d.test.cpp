#include <doctest/doctest.h>

#include <mssplace/autograd/gradcheck.hpp>
#include <mssplace/ops/pool2d.hpp>
#include <cmath>
#include <limits>
#include <string>

#include "support/testing.hpp"

using namespace mssplace;

namespace {
// Distinct values (a shuffled ramp), so no window has a tie and finite differences are exact.
Tensor<double> distinct(const Shape& s, std::uint64_t seed) {
  auto t = Tensor<double>::empty(s);
  std::vector<index_t> perm(static_cast<std::size_t>(t.numel()));
  for (std::size_t i = 0; i < perm.size(); ++i) perm[i] = static_cast<index_t>(i);
  Rng rng(seed);
  for (std::size_t i = perm.size(); i > 1; --i) std::swap(perm[i - 1], perm[rng.below(i)]);
  for (index_t i = 0; i < t.numel(); ++i) t[i] = -1.0 + 2.0 * double(perm[static_cast<std::size_t>(i)]) / double(t.numel());
  return t;
}
}  // namespace

TEST_SUITE("ops") {
  TEST_CASE("max_pool2d gradients (finite differences, double)") {
    struct Cfg {
      Shape s;
      ops::Pool2dOptions o;
    };
    const Cfg cfgs[] = {{{2, 2, 9, 11}, {3, 2, 1}}, {{1, 3, 8, 8}, {2, 2, 0}}, {{1, 2, 7, 6}, {3, 1, 1}},
                        {{2, 1, 5, 7}, {3, 3, 0}}, {{1, 2, 10, 9}, {4, 2, 2}}};
    for (const auto& c : cfgs) {
      CAPTURE(c.s.str());
      CAPTURE(c.o.kernel);
      auto r = gradcheck([&](Context<double>&, const std::vector<Var<double>>& v) { return ops::max_pool2d(v[0], c.o); },
                         {distinct(c.s, 31)});
      CHECK_MESSAGE(r.ok, r.report);
      CHECK(r.max_rel_error < 1e-6);
    }
  }

  TEST_CASE("max_pool2d matches PyTorch (golden, float32)") {
    auto gf = testing::golden("conv_bn_pool");
    struct Case {
      const char* name;
      ops::Pool2dOptions o;
    };
    for (const Case& c : {Case{"pool_k3s2p1", {3, 2, 1}}, Case{"pool_k2s2p0", {2, 2, 0}}, Case{"pool_k3s1p1", {3, 1, 1}}}) {
      const std::string p = std::string(c.name) + ".";
      CAPTURE(c.name);
      Context<float> ctx(Mode::train);
      auto x = ctx.input(gf.get<float>(p + "x"), true);
      auto y = ops::max_pool2d(x, c.o);
      const auto ry = gf.get<float>(p + "y");
      REQUIRE(y.shape() == ry.shape());
      CHECK(y.value().to_vector() == ry.to_vector());  // max selects exact values
      ctx.backward(y, gf.get<float>(p + "gy"));
      CHECK(testing::max_rel_diff(x.grad(), gf.get<float>(p + "dx"), 1e-6) < 1e-5);
    }
  }

  TEST_CASE("max_pool2d ties pick the first maximum, padding is never selected") {
    Context<double> ctx(Mode::train);
    auto x = ctx.input(Tensor<double>::full({1, 1, 3, 3}, -5.0), true);
    auto y = ops::max_pool2d(x, {3, 2, 1});  // output 2x2, all -5 (padding = -inf)
    CHECK(y.shape() == Shape{1, 1, 2, 2});
    for (index_t i = 0; i < 4; ++i) CHECK(y.value()[i] == -5.0);
    ctx.backward(y);
    // window (0,0) covers rows/cols 0..1 -> first is (0,0); (0,1) covers cols 1..2 -> (0,1)... each picks its
    // top-left in-image element: (0,0), (0,1), (1,0), (1,1).
    CHECK(x.grad().to_vector() == std::vector<double>{1, 1, 0, 1, 1, 0, 0, 0, 0});
  }

  TEST_CASE("max_pool2d propagates NaN and picks the last NaN, like PyTorch") {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    Context<double> ctx(Mode::train);
    auto x = ctx.input(Tensor<double>::from({1, 1, 2, 2}, {nan, 1, nan, 2}), true);
    auto y = ops::max_pool2d(x, {2, 2, 0});
    CHECK(std::isnan(y.value()[0]));
    ctx.backward(y);
    CHECK(x.grad()[2] == 1.0);  // torch.max_pool2d(..., return_indices=True) gives index 2
    CHECK(x.grad()[0] == 0.0);
  }

  TEST_CASE("max_pool2d bad shapes and options") {
    Context<float> ctx;
    auto x3 = ctx.input(Tensor<float>({1, 4, 4}));
    auto x = ctx.input(Tensor<float>({1, 1, 2, 2}));
    CHECK_THROWS_WITH_AS(ops::max_pool2d(x3), doctest::Contains("max_pool2d"), ShapeError);
    CHECK_THROWS_AS(ops::max_pool2d(x, {5, 1, 1}), ShapeError);
    CHECK_THROWS_AS(ops::max_pool2d(x, {3, 1, 2}), ValueError);  // padding > kernel/2
    CHECK_THROWS_AS(ops::max_pool2d(x, {3, 0, 1}), ValueError);
  }
}
