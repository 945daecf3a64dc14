#include <doctest/doctest.h>

#include <cmath>
#include <mssplace/autograd/param.hpp>
#include <mssplace/ops/gem.hpp>

#include "ops/dense_golden.hpp"

using namespace mssplace;
using V = std::vector<Var<double>>;

namespace {
// Values in [-0.5, 2] kept at least 0.02 away from the clamp floor eps = 1e-6.
Tensor<double> gem_input(const Shape& s, std::uint64_t seed) {
  auto t = testing::random_tensor(s, seed, -0.5, 2.0);
  for (index_t i = 0; i < t.numel(); ++i)
    if (std::abs(t[i]) < 0.02) t[i] = 0.4;
  return t;
}
// The composed definition clamp -> pow -> mean -> pow, for one row of m values.
double gem_ref(const double* x, index_t m, double p, double eps = 1e-6) {
  double s = 0;
  for (index_t i = 0; i < m; ++i) s += std::pow(std::max(x[i], eps), p);
  return std::pow(s / double(m), 1.0 / p);
}
}  // namespace

TEST_SUITE("ops") {
  TEST_CASE("gem forward equals the composed clamp-pow-mean-pow") {
    Context<double> ctx;
    const auto xt = gem_input({2, 3, 4, 5}, 21);
    auto x = ctx.input(xt);
    for (double p : {1.0, 3.0, 2.37, 0.5}) {
      CAPTURE(p);
      auto pv = ctx.input(Tensor<double>::full({1}, p));
      const auto y = ops::gem(x, pv).value();
      REQUIRE(y.shape() == Shape{2, 3});
      for (index_t r = 0; r < 6; ++r) CHECK(y[r] == doctest::Approx(gem_ref(xt.data() + r * 20, 20, p)).epsilon(1e-12));
      const auto y1 = ops::gem1d(ctx.input(xt.reshape({2, 3, 20})), pv).value();
      for (index_t r = 0; r < 6; ++r) CHECK(y1[r] == doctest::Approx(y[r]).epsilon(1e-14));
    }
    // p = 1 on positive inputs is the mean; a batch of one keeps its batch dim.
    auto ones = ctx.input(Tensor<double>::from({1, 1, 1, 2}, {1.0, 3.0}));
    auto y = ops::gem(ones, ctx.input(Tensor<double>::full({1}, 1.0)));
    CHECK(y.shape() == Shape{1, 1});
    CHECK(y.item() == doctest::Approx(2.0));
    // All values below eps pool to eps.
    auto neg = ctx.input(Tensor<double>::full({1, 2, 3, 3}, -1.0));
    auto yn = ops::gem(neg, ctx.input(Tensor<double>::full({1}, 3.0))).value();
    CHECK(yn[0] == doctest::Approx(1e-6).epsilon(1e-9));
  }

  TEST_CASE("gem gradients for x and p (finite differences, double)") {
    for (const Shape& s : {Shape{1, 1, 1, 1}, Shape{2, 3, 5, 7}, Shape{3, 2, 1, 4}}) {
      for (double p : {3.0, 2.3}) {
        CAPTURE(s);
        CAPTURE(p);
        testing::expect_gradcheck([](const V& v) { return ops::gem(v[0], v[1]); },
                                  {gem_input(s, 31), Tensor<double>::full({1}, p)});
      }
    }
    for (const Shape& s : {Shape{2, 3, 4}, Shape{1, 5, 1}, Shape{3, 1, 7}})
      testing::expect_gradcheck([](const V& v) { return ops::gem1d(v[0], v[1]); },
                                {gem_input(s, 32), Tensor<double>::full({1}, 3.0)});
    // Large enough for the parallel path.
    GradcheckOptions o;
    o.max_elems = 300;
    testing::expect_gradcheck([](const V& v) { return ops::gem(v[0], v[1]); },
                              {gem_input({4, 32, 14, 20}, 33), Tensor<double>::full({1}, 3.0)}, o);
  }

  TEST_CASE("gem p as a Param accumulates into Param::grad") {
    Param<double> p({1});
    p.value[0] = 3.0;
    auto r = gradcheck([&](Context<double>& c, const V& v) { return ops::gem(v[0], c.param(p)); },
                       {gem_input({2, 4, 3, 3}, 34)}, {&p});
    CHECK_MESSAGE(r.ok, r.report);
    // Values below eps get no gradient (the clamp), but p still does.
    Context<double> ctx(Mode::train);
    auto x = ctx.input(Tensor<double>::from({1, 1, 1, 3}, {-1.0, 0.5, 2.0}), true);
    auto pv = ctx.input(Tensor<double>::full({1}, 3.0), true);
    ctx.backward(ops::gem(x, pv));
    CHECK(x.grad()[0] == 0.0);
    CHECK(x.grad()[1] > 0.0);
    CHECK(pv.grad()[0] != 0.0);
  }

  TEST_CASE("gem matches PyTorch (float32 golden)") {
    using testing::FloatVars;
    auto f = [](const FloatVars& x, const FloatVars& e) { return FloatVars{ops::gem(x[0], e[0])}; };
    testing::check_dense_golden("gem_p3", 1, f, {"p"});
    testing::check_dense_golden("gem_p23", 1, f, {"p"});
    testing::check_dense_golden(
        "gem1d", 1, [](const FloatVars& x, const FloatVars& e) { return FloatVars{ops::gem1d(x[0], e[0])}; }, {"p"});
  }

  TEST_CASE("gem rejects bad shapes and p") {
    Context<float> ctx;
    auto x4 = ctx.input(Tensor<float>::full({2, 3, 4, 4}, 1.0f));
    auto x3 = ctx.input(Tensor<float>::full({2, 3, 4}, 1.0f));
    auto p = ctx.input(Tensor<float>::full({1}, 3.0f));
    CHECK_THROWS_AS(ops::gem(x3, p), ShapeError);
    CHECK_THROWS_AS(ops::gem1d(x4, p), ShapeError);
    CHECK_THROWS_AS(ops::gem(x4, ctx.input(Tensor<float>::full({2}, 3.0f))), ShapeError);
    CHECK_THROWS_AS(ops::gem(x4, ctx.input(Tensor<float>::full({1}, 0.0f))), ValueError);
    CHECK_THROWS_AS(ops::gem(ctx.input(Tensor<float>({2, 3, 0, 4})), p), ShapeError);
    try {
      ops::gem(x3, p);
    } catch (const ShapeError& e) {
      CHECK(std::string(e.what()).find("gem") != std::string::npos);
      CHECK(std::string(e.what()).find("[2, 3, 4]") != std::string::npos);
    }
  }
}
