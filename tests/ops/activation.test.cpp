#include <doctest/doctest.h>

#include <cmath>
#include <mssplace/ops/activation.hpp>

#include "ops/dense_golden.hpp"

using namespace mssplace;
using V = std::vector<Var<double>>;

namespace {
// Uniform values whose magnitude is at least gap (away from relu's kink at 0).
Tensor<double> away_from_zero(const Shape& s, std::uint64_t seed, double gap = 0.05) {
  auto t = testing::random_tensor(s, seed, -2, 2);
  for (index_t i = 0; i < t.numel(); ++i)
    if (std::abs(t[i]) < gap) t[i] = t[i] < 0 ? -0.5 : 0.5;
  return t;
}
}  // namespace

TEST_SUITE("ops") {
  TEST_CASE("activation forward values") {
    Context<double> ctx;
    auto x = ctx.input(Tensor<double>::from({5}, {-2.0, -0.5, 0.0, 0.5, 3.0}));
    const auto r = ops::relu(x).value();
    CHECK(r.to_vector() == std::vector<double>{0, 0, 0, 0.5, 3.0});
    const auto g = ops::gelu(x).value();
    for (index_t i = 0; i < 5; ++i) {
      const double v = x.value()[i];
      CHECK(g[i] == doctest::Approx(0.5 * v * (1 + std::erf(v / std::sqrt(2.0)))).epsilon(1e-14));
    }
    const auto s = ops::sigmoid(x).value();
    for (index_t i = 0; i < 5; ++i) CHECK(s[i] == doctest::Approx(1 / (1 + std::exp(-x.value()[i]))).epsilon(1e-14));
    // No overflow far from 0.
    auto big = ctx.input(Tensor<float>::from({2}, {-200.0f, 200.0f}).cast<double>());
    const auto sb = ops::sigmoid(big).value();
    CHECK(sb[0] >= 0.0);
    CHECK(sb[0] < 1e-80);
    CHECK(sb[1] == 1.0);
    Context<float> cf;
    auto bf = cf.input(Tensor<float>::from({2}, {-200.0f, 200.0f}));
    const auto sf = ops::sigmoid(bf).value();
    CHECK(std::isfinite(sf[0]));
    CHECK(sf[1] == 1.0f);
  }

  TEST_CASE("activation gradients (finite differences, double)") {
    for (const Shape& s : {Shape{7}, Shape{3, 5}, Shape{2, 3, 5, 7}}) {
      CAPTURE(s);
      testing::expect_gradcheck([](const V& v) { return ops::relu(v[0]); }, {away_from_zero(s, 1)});
      testing::expect_gradcheck([](const V& v) { return ops::gelu(v[0]); },
                                {testing::random_tensor(s, 2, -4, 4)});
      testing::expect_gradcheck([](const V& v) { return ops::sigmoid(v[0]); },
                                {testing::random_tensor(s, 3, -6, 6)});
    }
    // Large tensor: exercises the parallel chunks (probed at evenly spaced elements).
    GradcheckOptions o;
    o.max_elems = 200;
    testing::expect_gradcheck([](const V& v) { return ops::gelu(ops::relu(v[0])); }, {away_from_zero({5, 9000}, 4)},
                              o);
  }

  TEST_CASE("activations match PyTorch (float32 golden)") {
    using testing::FloatVars;
    testing::check_dense_golden("relu", 1, [](const FloatVars& x, const FloatVars&) { return FloatVars{ops::relu(x[0])}; });
    testing::check_dense_golden("gelu", 1, [](const FloatVars& x, const FloatVars&) { return FloatVars{ops::gelu(x[0])}; });
    testing::check_dense_golden("sigmoid", 1,
                                [](const FloatVars& x, const FloatVars&) { return FloatVars{ops::sigmoid(x[0])}; });
  }

  TEST_CASE("relu of an eval-mode, no-grad input records no backward") {
    Context<float> ctx(Mode::eval);
    auto x = ctx.input(Tensor<float>::full({3}, -1.0f), false);
    auto y = ops::relu(x);
    CHECK_FALSE(y.requires_grad());
    CHECK(y.value().to_vector() == std::vector<float>{0, 0, 0});
  }
}
