#include <doctest/doctest.h>

#include <mssplace/autograd/gradcheck.hpp>
#include <mssplace/ops/conv2d.hpp>
#include <string>

#include "support/testing.hpp"

using namespace mssplace;

namespace {
// Every |a - b| <= rtol * (|b| + max|b| * 0.1): relative, with a floor for near-zero entries.
void check_close(const Tensor<float>& a, const Tensor<float>& b, const std::string& what, double rtol = 1e-4) {
  REQUIRE_MESSAGE(a.shape() == b.shape(), what, ": ", a.shape().str(), " vs ", b.shape().str());
  const double scale = b.array().abs().maxCoeff();
  double worst = 0;
  for (index_t i = 0; i < a.numel(); ++i) {
    const double d = std::abs(double(a[i]) - double(b[i])) / (std::abs(double(b[i])) + 0.1 * scale + 1e-30);
    worst = std::max(worst, d);
  }
  CHECK_MESSAGE(worst <= rtol, what, ": worst relative error ", worst);
}

struct ConvCfg {
  index_t n, cin, h, w, cout, k;
  int stride, pad;
  bool bias;
};
}  // namespace

TEST_SUITE("ops") {
  TEST_CASE("conv2d gradients (finite differences, double)") {
    const ConvCfg cfgs[] = {
        {2, 2, 5, 6, 3, 3, 1, 1, true},   {1, 2, 7, 5, 2, 3, 2, 1, false}, {2, 2, 9, 8, 2, 7, 2, 3, true},
        {2, 3, 4, 5, 2, 1, 1, 0, true},   {1, 3, 5, 5, 2, 1, 2, 0, false}, {3, 1, 6, 7, 2, 3, 1, 0, false},
        {1, 2, 4, 4, 3, 3, 2, 0, true},   {2, 1, 3, 3, 2, 3, 1, 3, false},  // padding wider than the image reach
    };
    for (const auto& c : cfgs) {
      CAPTURE(c.k);
      CAPTURE(c.stride);
      CAPTURE(c.pad);
      CAPTURE(c.bias);
      std::vector<Tensor<double>> in = {testing::random_tensor({c.n, c.cin, c.h, c.w}, 11),
                                        testing::random_tensor({c.cout, c.cin, c.k, c.k}, 12)};
      if (c.bias) in.push_back(testing::random_tensor({c.cout}, 13));
      ops::Conv2dOptions o{c.stride, c.pad};
      auto r = gradcheck(
          [&](Context<double>&, const std::vector<Var<double>>& v) {
            return ops::conv2d(v[0], v[1], c.bias ? &v[2] : nullptr, o);
          },
          in);
      CHECK_MESSAGE(r.ok, r.report);
      CHECK(r.rel_checked > 0);
      CHECK(r.max_rel_error < 1e-6);
    }
  }

  TEST_CASE("conv2d gradients with one im2col block per output row") {
    ops::detail::conv_block_floats() = 1;
    std::vector<Tensor<double>> in = {testing::random_tensor({2, 2, 7, 6}, 14), testing::random_tensor({3, 2, 3, 3}, 15),
                                      testing::random_tensor({3}, 16)};
    auto r = gradcheck(
        [&](Context<double>&, const std::vector<Var<double>>& v) { return ops::conv2d(v[0], v[1], &v[2], {2, 1}); },
        in);
    ops::detail::conv_block_floats() = index_t{1} << 19;
    CHECK_MESSAGE(r.ok, r.report);
  }

  TEST_CASE("conv2d output size follows PyTorch's floor rule") {
    Context<float> ctx;
    auto x = ctx.input(Tensor<float>({1, 3, 17, 15}));
    auto w = ctx.input(Tensor<float>({8, 3, 7, 7}));
    CHECK(ops::conv2d(x, w, nullptr, {2, 3}).shape() == Shape{1, 8, 9, 8});
    auto w1 = ctx.input(Tensor<float>({4, 3, 1, 1}));
    CHECK(ops::conv2d(x, w1, nullptr, {2, 0}).shape() == Shape{1, 4, 9, 8});
  }

  TEST_CASE("conv2d matches PyTorch (golden, float32)") {
    auto gf = testing::golden("conv_bn_pool");
    for (const char* name : {"conv_k3s1p1_bias", "conv_k3s2p1_nobias", "conv_k7s2p3_nobias", "conv_k1s1p0_bias",
                             "conv_k1s2p0_nobias", "conv_k3s1p0_bias"}) {
      const std::string p = std::string(name) + ".";
      CAPTURE(name);
      const bool has_bias = gf.contains(p + "b");
      const auto wt = gf.get<float>(p + "w");
      const int k = static_cast<int>(wt.dim(2));
      const std::string sname(name);
      const int stride = sname.find("s2") != std::string::npos ? 2 : 1;
      const int pad = k == 7 ? 3 : (sname.find("p1") != std::string::npos ? 1 : 0);
      // batch split across threads / whole-pool GEMMs; one im2col block / a block per output row
      for (auto [per, block] : {std::pair{1, index_t{1} << 19}, std::pair{0, index_t{1} << 19}, std::pair{1, index_t{1}}}) {
        ops::detail::conv_items_per_thread() = per;
        ops::detail::conv_block_floats() = block;
        Context<float> ctx(Mode::train);
        auto x = ctx.input(gf.get<float>(p + "x"), true);
        auto w = ctx.input(wt, true);
        Var<float> b;
        if (has_bias) b = ctx.input(gf.get<float>(p + "b"), true);
        auto y = ops::conv2d(x, w, has_bias ? &b : nullptr, {stride, pad});
        check_close(y.value(), gf.get<float>(p + "y"), p + "y");
        ctx.backward(y, gf.get<float>(p + "gy"));
        check_close(x.grad(), gf.get<float>(p + "dx"), p + "dx");
        check_close(w.grad(), gf.get<float>(p + "dw"), p + "dw");
        if (has_bias) check_close(b.grad(), gf.get<float>(p + "db"), p + "db");
      }
      ops::detail::conv_items_per_thread() = 1;
      ops::detail::conv_block_floats() = index_t{1} << 19;
    }
  }

  TEST_CASE("conv2d without an input gradient still gives weight gradients") {
    Context<double> ctx(Mode::train);
    auto x = ctx.input(testing::random_tensor({2, 2, 5, 5}, 3), false);
    auto w = ctx.input(testing::random_tensor({3, 2, 3, 3}, 4), true);
    auto y = ops::conv2d(x, w, nullptr, {1, 1});
    ctx.backward(y);
    CHECK(w.grad().defined());
    CHECK_FALSE(x.requires_grad());
  }

  TEST_CASE("conv2d bad shapes throw ShapeError naming the op") {
    Context<float> ctx;
    auto x = ctx.input(Tensor<float>({1, 3, 8, 8}));
    auto w_bad_c = ctx.input(Tensor<float>({4, 2, 3, 3}));
    auto w_3d = ctx.input(Tensor<float>({4, 3, 3}));
    auto w_big = ctx.input(Tensor<float>({4, 3, 11, 11}));
    auto w = ctx.input(Tensor<float>({4, 3, 3, 3}));
    auto b_bad = ctx.input(Tensor<float>({5}));
    auto x3 = ctx.input(Tensor<float>({3, 8, 8}));
    CHECK_THROWS_WITH_AS(ops::conv2d(x, w_bad_c, nullptr), doctest::Contains("conv2d"), ShapeError);
    CHECK_THROWS_AS(ops::conv2d(x, w_3d, nullptr), ShapeError);
    CHECK_THROWS_AS(ops::conv2d(x, w_big, nullptr), ShapeError);
    CHECK_THROWS_WITH_AS(ops::conv2d(x, w, &b_bad), doctest::Contains("bias"), ShapeError);
    CHECK_THROWS_AS(ops::conv2d(x3, w, nullptr), ShapeError);
    CHECK_THROWS_AS(ops::conv2d(x, w, nullptr, {0, 1}), ValueError);
  }
}
