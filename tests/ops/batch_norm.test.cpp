#include <doctest/doctest.h>

#include <mssplace/autograd/gradcheck.hpp>
#include <mssplace/ops/batch_norm.hpp>
#include <cmath>
#include <string>

#include "support/testing.hpp"

using namespace mssplace;

namespace {
void check_close_bn(const Tensor<float>& a, const Tensor<float>& b, const std::string& what, double rtol = 1e-4) {
  REQUIRE_MESSAGE(a.shape() == b.shape(), what, ": ", a.shape().str(), " vs ", b.shape().str());
  const double scale = b.array().abs().maxCoeff();
  double worst = 0;
  for (index_t i = 0; i < a.numel(); ++i)
    worst = std::max(worst, std::abs(double(a[i]) - double(b[i])) / (std::abs(double(b[i])) + 0.1 * scale + 1e-30));
  CHECK_MESSAGE(worst <= rtol, what, ": worst relative error ", worst);
}
}  // namespace

TEST_SUITE("ops") {
  TEST_CASE("batch_norm gradients (finite differences, double)") {
    for (Mode mode : {Mode::train, Mode::eval}) {
      for (const Shape& s : {Shape{3, 4, 3, 5}, Shape{5, 3}, Shape{3, 2, 1, 1}, Shape{1, 3, 2, 3}}) {
        CAPTURE(s.str());
        CAPTURE(mode == Mode::train);
        const index_t C = s[1];
        Tensor<double> rm = testing::random_tensor({C}, 21, -0.2, 0.2);
        Tensor<double> rv = testing::random_tensor({C}, 22, 0.5, 1.5);
        GradcheckOptions opt;
        opt.mode = mode;
        auto r = gradcheck(
            [&](Context<double>&, const std::vector<Var<double>>& v) {
              return ops::batch_norm(v[0], v[1], v[2], rm, rv);
            },
            {testing::random_tensor(s, 23, -2, 2), testing::random_tensor({C}, 24, 0.5, 1.5),
             testing::random_tensor({C}, 25)},
            {}, opt);
        CHECK_MESSAGE(r.ok, r.report);
        CHECK(r.max_rel_error < 1e-6);
      }
    }
  }

  TEST_CASE("batch_norm matches PyTorch (golden, float32), running stats after one step") {
    auto gf = testing::golden("conv_bn_pool");
    for (const char* name : {"bn2d_train", "bn2d_eval", "bn1d_train", "bn1d_eval"}) {
      const std::string p = std::string(name) + ".";
      CAPTURE(name);
      const bool train = std::string(name).find("train") != std::string::npos;
      Context<float> ctx(train ? Mode::train : Mode::eval);
      auto x = ctx.input(gf.get<float>(p + "x"), true);
      auto w = ctx.input(gf.get<float>(p + "w"), true);
      auto b = ctx.input(gf.get<float>(p + "b"), true);
      Tensor<float> rm = gf.get<float>(p + "rm0"), rv = gf.get<float>(p + "rv0");
      auto y = ops::batch_norm(x, w, b, rm, rv);
      check_close_bn(y.value(), gf.get<float>(p + "y"), p + "y");
      check_close_bn(rm, gf.get<float>(p + "rm"), p + "running_mean");
      check_close_bn(rv, gf.get<float>(p + "rv"), p + "running_var");
      ctx.backward(y, gf.get<float>(p + "gy"));
      check_close_bn(x.grad(), gf.get<float>(p + "dx"), p + "dx");
      check_close_bn(w.grad(), gf.get<float>(p + "dw"), p + "dw");
      check_close_bn(b.grad(), gf.get<float>(p + "db"), p + "db");
    }
  }

  TEST_CASE("batch_norm: train normalises, eval leaves running stats alone") {
    Context<double> ctx(Mode::train);
    auto xt = testing::random_tensor({4, 2, 3, 3}, 5, -3, 5);
    auto x = ctx.input(xt);
    auto w = ctx.input(Tensor<double>::full({2}, 1.0));
    auto b = ctx.input(Tensor<double>({2}));
    Tensor<double> rm({2}), rv = Tensor<double>::full({2}, 1.0);
    auto y = ops::batch_norm(x, w, b, rm, rv);
    for (index_t c = 0; c < 2; ++c) {
      double s = 0, s2 = 0;
      for (index_t n = 0; n < 4; ++n)
        for (index_t q = 0; q < 9; ++q) {
          const double v = y.value()[(n * 2 + c) * 9 + q];
          s += v;
          s2 += v * v;
        }
      CHECK(s / 36 == doctest::Approx(0).epsilon(1e-9).scale(1));
      CHECK(s2 / 36 == doctest::Approx(1).epsilon(1e-4));
    }
    const auto rm1 = rm.clone(), rv1 = rv.clone();
    ctx.set_mode(Mode::eval);
    ops::batch_norm(x, w, b, rm, rv);
    CHECK(rm.to_vector() == rm1.to_vector());
    CHECK(rv.to_vector() == rv1.to_vector());
  }

  TEST_CASE("batch_norm train statistics stay exact when |mean| >> std (no E[x^2] - mu^2 cancellation)") {
    // x = 1000 + N(0, 1) in float: E[x^2] - mu^2 in float would lose every digit of the
    // variance; the one-pass sums are shifted by a value of the channel.
    const index_t N = 4, C = 3, H = 7, W = 9, M = N * H * W;
    Rng rng(5);
    auto x = Tensor<float>::empty(Shape{N, C, H, W});
    for (index_t i = 0; i < x.numel(); ++i) x[i] = 1000.0f + static_cast<float>(rng.normal());
    Context<float> ctx(Mode::train);
    auto rm = Tensor<float>(Shape{C}), rv = Tensor<float>::full(Shape{C}, 1.0f);
    auto y = ops::batch_norm(ctx.input(x), ctx.input(Tensor<float>::full(Shape{C}, 1.0f)),
                             ctx.input(Tensor<float>(Shape{C})), rm, rv, {.momentum = 1.0, .eps = 1e-5});
    for (index_t c = 0; c < C; ++c) {
      double mu = 0, var = 0;  // two-pass reference in double on the same float values
      for (index_t n = 0; n < N; ++n)
        for (index_t k = 0; k < H * W; ++k) mu += x[(n * C + c) * H * W + k];
      mu /= double(M);
      for (index_t n = 0; n < N; ++n)
        for (index_t k = 0; k < H * W; ++k) var += std::pow(x[(n * C + c) * H * W + k] - mu, 2);
      var /= double(M);
      CHECK(rm[c] == doctest::Approx(mu).epsilon(1e-7));
      CHECK(rv[c] == doctest::Approx(var * double(M) / double(M - 1)).epsilon(1e-5));
      for (index_t k = 0; k < H * W; ++k)  // y = a x + b in float rounds at |x| = 1000 (6e-5 each)
        CHECK(y.value()[c * H * W + k] == doctest::Approx((x[c * H * W + k] - mu) / std::sqrt(var + 1e-5)).epsilon(1e-3));
    }
  }

  TEST_CASE("batch_norm bad shapes and values") {
    Context<float> ctx(Mode::train);
    auto x = ctx.input(Tensor<float>({2, 3, 4, 4}));
    auto w = ctx.input(Tensor<float>({3}));
    auto w4 = ctx.input(Tensor<float>({4}));
    auto b = ctx.input(Tensor<float>({3}));
    auto x3 = ctx.input(Tensor<float>({2, 3, 4}));
    auto x1 = ctx.input(Tensor<float>({1, 3}));
    Tensor<float> rm({3}), rv({3}), rm4({4});
    CHECK_THROWS_WITH_AS(ops::batch_norm(x, w4, b, rm, rv), doctest::Contains("batch_norm: weight"), ShapeError);
    CHECK_THROWS_AS(ops::batch_norm(x, w, b, rm4, rv), ShapeError);
    CHECK_THROWS_WITH_AS(ops::batch_norm(x3, w, b, rm, rv), doctest::Contains("[2, 3, 4]"), ShapeError);
    CHECK_THROWS_AS(ops::batch_norm(x1, w, b, rm, rv), ValueError);  // one value per channel in train
    ctx.set_mode(Mode::eval);
    CHECK_NOTHROW(ops::batch_norm(x1, w, b, rm, rv));
  }
}
