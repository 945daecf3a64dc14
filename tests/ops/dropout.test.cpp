// Dropout cannot be compared with PyTorch value by value: torch's generator
// (Philox/mt19937 with its own draw order) is not reproduced, so the masks
// differ. We check the statistics, the scaling, eval identity and that a
// given Context seed always gives the same mask.
#include <doctest/doctest.h>

#include <cmath>
#include <mssplace/ops/dropout.hpp>

#include "ops/dense_golden.hpp"

using namespace mssplace;
using V = std::vector<Var<double>>;

TEST_SUITE("ops") {
  TEST_CASE("dropout train: keep rate, scaling, mean preserved") {
    for (double p : {0.1, 0.5, 0.8}) {
      CAPTURE(p);
      Context<float> ctx(Mode::train, 42);
      const index_t n = 200000;
      auto x = ctx.input(Tensor<float>::full({n}, 2.0f));
      const auto y = ops::dropout(x, p).value();
      index_t kept = 0;
      double sum = 0;
      for (index_t i = 0; i < n; ++i) {
        if (y[i] != 0.0f) {
          ++kept;
          CHECK(y[i] == doctest::Approx(2.0 / (1.0 - p)).epsilon(1e-6));
        }
        sum += y[i];
      }
      // Binomial(n, 1-p): 5 standard deviations.
      const double sd = std::sqrt(n * p * (1 - p));
      CHECK(std::abs(double(kept) - n * (1 - p)) < 5 * sd);
      CHECK(sum / n == doctest::Approx(2.0).epsilon(0.02));
    }
  }

  TEST_CASE("dropout: eval identity, p = 0 and p = 1, bad p") {
    Context<float> ev(Mode::eval, 1);
    auto x = ev.input(testing::random_tensor_f({3, 4}, 5), true);
    auto y = ops::dropout(x, 0.5);
    CHECK(y.value().to_vector() == x.value().to_vector());
    Context<float> tr(Mode::train, 1);
    auto xt = tr.input(testing::random_tensor_f({3, 4}, 5), true);
    CHECK(ops::dropout(xt, 0.0).value().to_vector() == xt.value().to_vector());
    auto z = ops::dropout(xt, 1.0);
    CHECK(z.value().array().abs().maxCoeff() == 0.0f);
    tr.backward(ops::sum_all(z));
    REQUIRE(xt.grad().defined());
    CHECK(xt.grad().array().abs().maxCoeff() == 0.0f);
    CHECK_THROWS_AS(ops::dropout(xt, -0.1), ValueError);
    CHECK_THROWS_AS(ops::dropout(xt, 1.5), ValueError);
  }

  TEST_CASE("dropout: same seed same mask, different seed different mask, gradient uses the mask") {
    auto run = [](std::uint64_t seed) {
      Context<float> ctx(Mode::train, seed);
      auto x = ctx.input(Tensor<float>::full({1000}, 1.0f), true);
      auto y = ops::dropout(x, 0.5);
      ctx.backward(y);
      CHECK(x.grad().to_vector() == y.value().to_vector());  // dx = mask (x = 1, g = 1)
      return y.value().to_vector();
    };
    CHECK(run(7) == run(7));
    CHECK(run(7) != run(8));
    // Two dropouts in one Context draw successive masks.
    Context<float> ctx(Mode::train, 7);
    auto x = ctx.input(Tensor<float>::full({1000}, 1.0f));
    CHECK(ops::dropout(x, 0.5).value().to_vector() != ops::dropout(x, 0.5).value().to_vector());
  }

  TEST_CASE("dropout gradient (finite differences, double, the Context seed fixes the mask)") {
    GradcheckOptions o;
    o.mode = Mode::train;
    for (const Shape& s : {Shape{7}, Shape{3, 5, 2}}) {
      CAPTURE(s);
      testing::expect_gradcheck([](const V& v) { return ops::dropout(v[0], 0.3); }, {testing::random_tensor(s, 3)}, o);
    }
    o.mode = Mode::eval;
    testing::expect_gradcheck([](const V& v) { return ops::scale(ops::dropout(v[0], 0.3), 2.0); },
                              {testing::random_tensor({4, 3}, 4)}, o);
  }
}
