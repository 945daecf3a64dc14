#include <doctest/doctest.h>

#include <mssplace/autograd/gradcheck.hpp>
#include <mssplace/ops/activation.hpp>
#include <mssplace/ops/batch_norm.hpp>
#include <mssplace/ops/elementwise.hpp>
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

  TEST_CASE("batch_norm_relu gradients (finite differences, double), with and without a residual") {
    for (Mode mode : {Mode::train, Mode::eval}) {
      for (const Shape& s : {Shape{3, 4, 3, 5}, Shape{6, 3}}) {
        for (bool res : {false, true}) {
          CAPTURE(s.str());
          CAPTURE(mode == Mode::train);
          CAPTURE(res);
          const index_t C = s[1];
          Tensor<double> rm = testing::random_tensor({C}, 21, -0.2, 0.2);
          Tensor<double> rv = testing::random_tensor({C}, 22, 0.5, 1.5);
          GradcheckOptions opt;
          opt.mode = mode;
          std::vector<Tensor<double>> in = {testing::random_tensor(s, 23, -2, 2), testing::random_tensor({C}, 24, 0.5, 1.5),
                                            testing::random_tensor({C}, 25)};
          if (res) in.push_back(testing::random_tensor(s, 26, -1, 1));
          auto r = gradcheck(
              [&](Context<double>&, const std::vector<Var<double>>& v) {
                return ops::batch_norm_relu(v[0], v[1], v[2], rm, rv, {}, res ? &v[3] : nullptr);
              },
              in, {}, opt);
          CHECK_MESSAGE(r.ok, r.report);
          CHECK(r.max_rel_error < 1e-6);
          CHECK(r.checked > 0);
        }
      }
    }
  }

  TEST_CASE("batch_norm_relu equals relu(batch_norm(x) + r): values, running stats and gradients") {
    // float32 at a ResNet-like shape; every element of the result and of the four gradients.
    for (int variant = 0; variant < 3; ++variant) {  // 0: no residual, 1: residual, 2: the residual is x itself
      CAPTURE(variant);
      const Shape s{2, 8, 7, 9};
      Tensor<float> rm_a = testing::random_tensor_f({8}, 31, -0.2, 0.2), rv_a = testing::random_tensor_f({8}, 32, 0.5, 1.5);
      Tensor<float> rm_b = rm_a.clone(), rv_b = rv_a.clone();
      const Tensor<float> xv = testing::random_tensor_f(s, 33, -2, 2), wv = testing::random_tensor_f({8}, 34, 0.5, 1.5),
                          bv = testing::random_tensor_f({8}, 35), rv0 = testing::random_tensor_f(s, 36, -1, 1),
                          gy = testing::random_tensor_f(s, 37);
      Context<float> ca(Mode::train), cb(Mode::train);
      auto xa = ca.input(xv, true), wa = ca.input(wv, true), ba = ca.input(bv, true), ra = ca.input(rv0, true);
      auto xb = cb.input(xv, true), wb = cb.input(wv, true), bb = cb.input(bv, true), rb = cb.input(rv0, true);
      const Var<float>* res_a = variant == 0 ? nullptr : variant == 1 ? &ra : &xa;
      auto ya = ops::batch_norm_relu(xa, wa, ba, rm_a, rv_a, {}, res_a);
      auto zb = ops::batch_norm(xb, wb, bb, rm_b, rv_b);
      if (variant == 1) zb = ops::add(zb, rb);
      if (variant == 2) zb = ops::add(zb, xb);
      auto yb = ops::relu(zb);
      check_close_bn(ya.value(), yb.value(), "y", 1e-6);
      check_close_bn(rm_a, rm_b, "running_mean", 0);
      check_close_bn(rv_a, rv_b, "running_var", 0);
      ca.backward(ya, gy);
      cb.backward(yb, gy);
      check_close_bn(xa.grad(), xb.grad(), "dx", 1e-5);
      check_close_bn(wa.grad(), wb.grad(), "dweight", 1e-5);
      check_close_bn(ba.grad(), bb.grad(), "dbias", 1e-5);
      if (variant == 1) check_close_bn(ra.grad(), rb.grad(), "dresidual", 0);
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
    auto r5 = ctx.input(Tensor<float>({2, 3, 4, 5}));
    CHECK_THROWS_WITH_AS(ops::batch_norm_relu(x, w, b, rm, rv, {}, &r5), doctest::Contains("batch_norm_relu: residual"),
                         ShapeError);
    CHECK_THROWS_WITH_AS(ops::batch_norm_relu(x, w4, b, rm, rv), doctest::Contains("batch_norm_relu: weight"), ShapeError);
    ctx.set_mode(Mode::eval);
    CHECK_NOTHROW(ops::batch_norm(x1, w, b, rm, rv));
  }
}
