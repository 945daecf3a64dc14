#include <doctest/doctest.h>

#include <mssplace/autograd/gradcheck.hpp>
#include <mssplace/ops/conv2d.hpp>
#include <cmath>
#include <string>

#include "support/testing.hpp"

using namespace mssplace;

namespace {
struct Cfg {
  index_t n, cin, h, w, cout;
  int pad;
  bool bias;
};

// Restores the conv knobs when a test case ends (also on failure).
struct Knobs {
  ~Knobs() {
    ops::detail::conv_algorithm() = ops::detail::ConvAlgo::automatic;
    kernels::winograd::block_floats() = index_t{1} << 18;
    kernels::winograd::winograd_tile() = 0;
  }
};

struct Run {
  Tensor<double> y, gx, gw, gb;
};

// Forward and backward (seeded by a fixed random gy) of conv2d 3x3 stride 1 on one path.
Run run(const Cfg& c, ops::detail::ConvAlgo algo) {
  ops::detail::conv_algorithm() = algo;
  const auto x = testing::random_tensor({c.n, c.cin, c.h, c.w}, 21);
  Param<double> w, b;
  w.value = testing::random_tensor({c.cout, c.cin, 3, 3}, 22);
  b.value = testing::random_tensor({c.cout}, 23);
  Context<double> ctx(Mode::train);
  auto xv = ctx.input(x, true);
  auto wv = ctx.param(w);
  auto bv = ctx.param(b);
  auto y = ops::conv2d(xv, wv, c.bias ? &bv : nullptr, {1, c.pad});
  ctx.backward(y, testing::random_tensor(y.shape(), 24));
  return {y.value().clone(), xv.grad().clone(), w.grad.clone(), b.grad.clone()};
}
}  // namespace

TEST_SUITE("kernels") {
  TEST_CASE("conv2d Winograd equals im2col in double (tiles 2 and 4, odd sizes, paddings 0/1/2, several blocks)") {
    Knobs k;
    const Cfg cfgs[] = {
        {1, 3, 5, 7, 2, 1, true},  {2, 2, 6, 6, 3, 0, false}, {3, 4, 7, 5, 5, 2, true},   {1, 1, 3, 3, 1, 0, true},
        {2, 5, 9, 4, 3, 1, false}, {1, 2, 4, 11, 2, 2, true}, {4, 3, 5, 6, 4, 1, true},    {2, 3, 13, 17, 4, 1, true},
        {1, 2, 21, 38, 3, 0, false}, {2, 4, 10, 9, 2, 2, true}, {1, 2, 6, 70, 2, 1, true},  // > 16 tiles per row
    };
    for (index_t tile : {2, 4})
    for (index_t bf : {index_t{1} << 18, index_t{1}, index_t{300}}) {  // one block / one tile row / mixed images
      kernels::winograd::winograd_tile() = tile;
      kernels::winograd::block_floats() = bf;
      for (const auto& c : cfgs) {
        CAPTURE(tile);
        CAPTURE(bf);
        CAPTURE(c.n);
        CAPTURE(c.h);
        CAPTURE(c.w);
        CAPTURE(c.pad);
        // Element-wise relative differences (floor 1e-9): rounding-level for either tile
        // (up to ~5e-12 on small elements with tile 4), far below any real mistake (~1).
        const Run a = run(c, ops::detail::ConvAlgo::winograd), r = run(c, ops::detail::ConvAlgo::im2col);
        CHECK(testing::max_rel_diff(a.y, r.y, 1e-9) < 1e-10);
        CHECK(testing::max_rel_diff(a.gx, r.gx, 1e-9) < 1e-10);
        CHECK(testing::max_rel_diff(a.gw, r.gw, 1e-9) < 1e-10);
        if (c.bias) CHECK(testing::max_rel_diff(a.gb, r.gb, 1e-9) < 1e-10);
      }
    }
  }

  TEST_CASE("conv2d Winograd gradients (finite differences, double)") {
    Knobs k;
    ops::detail::conv_algorithm() = ops::detail::ConvAlgo::winograd;
    const Cfg cfgs[] = {{2, 3, 5, 6, 2, 1, true}, {1, 2, 7, 5, 3, 0, false}, {2, 2, 4, 3, 2, 2, true}};
    for (index_t tile : {2, 4})
    for (const auto& c : cfgs) {
      kernels::winograd::winograd_tile() = tile;
      CAPTURE(tile);
      CAPTURE(c.pad);
      std::vector<Tensor<double>> in = {testing::random_tensor({c.n, c.cin, c.h, c.w}, 31),
                                        testing::random_tensor({c.cout, c.cin, 3, 3}, 32)};
      if (c.bias) in.push_back(testing::random_tensor({c.cout}, 33));
      auto r = gradcheck(
          [&](Context<double>&, const std::vector<Var<double>>& v) {
            return ops::conv2d(v[0], v[1], c.bias ? &v[2] : nullptr, {1, c.pad});
          },
          in);
      CHECK_MESSAGE(r.ok, r.report);
      CHECK(r.max_rel_error < 1e-6);
    }
  }

  TEST_CASE("Winograd backward assigns a fresh dx and a fresh dU: every element written, none read") {
    Knobs k;
    const Cfg cfgs[] = {{2, 3, 9, 11, 2, 1, false}, {1, 2, 10, 7, 3, 0, false}, {2, 2, 8, 6, 2, 2, false},
                        {1, 2, 5, 70, 2, 1, false}};
    for (index_t tile : {2, 4})
      for (index_t bf : {index_t{1} << 18, index_t{1}, index_t{300}})  // one block / one tile row / mixed
        for (const auto& c : cfgs) {
          CAPTURE(tile);
          CAPTURE(bf);
          CAPTURE(c.pad);
          CAPTURE(c.w);
          kernels::winograd::block_floats() = bf;
          const index_t Ho = c.h + 2 * c.pad - 2, Wo = c.w + 2 * c.pad - 2;
          const kernels::winograd::Geom g{c.n, c.cin, c.h, c.w, c.cout, c.pad, Ho, Wo, tile};
          const auto x = testing::random_tensor({c.n, c.cin, c.h, c.w}, 41);
          const auto w = testing::random_tensor({c.cout, c.cin, 3, 3}, 42);
          const auto dy = testing::random_tensor({c.n, c.cout, Ho, Wo}, 43);
          Tensor<double> U(Shape{g.a2(), g.O, g.C});
          kernels::winograd::weight_transform(w.data(), g, U.data());
          Tensor<double> added = Tensor<double>::full(x.shape(), 0.0);
          Tensor<double> assigned = Tensor<double>::full(x.shape(), std::nan(""));  // read anywhere: NaN out
          kernels::winograd::backward(x.data(), dy.data(), U.data(), g, index_t{0}, c.n, static_cast<double*>(nullptr), added.data(), false);
          kernels::winograd::backward(x.data(), dy.data(), U.data(), g, index_t{0}, c.n, static_cast<double*>(nullptr), assigned.data(), true);
          for (index_t i = 0; i < x.numel(); ++i) {
            CAPTURE(i);
            REQUIRE(assigned[i] == added[i]);
          }
          // dU the same way (the first tile block's GEMMs assign it, later blocks add)
          Tensor<double> dU_added = Tensor<double>::full(U.shape(), 0.0);
          Tensor<double> dU_assigned = Tensor<double>::full(U.shape(), std::nan(""));
          kernels::winograd::backward(x.data(), dy.data(), U.data(), g, index_t{0}, c.n, dU_added.data(), static_cast<double*>(nullptr));
          kernels::winograd::backward(x.data(), dy.data(), U.data(), g, index_t{0}, c.n, dU_assigned.data(), static_cast<double*>(nullptr),
                                      false, true);
          for (index_t i = 0; i < U.numel(); ++i) {
            CAPTURE(i);
            REQUIRE(dU_assigned[i] == dU_added[i]);
          }
        }
  }

  // F(4x4, 3x3) multiplies by up to 8 in A^T and 5 in B^T, so its float rounding is ~10x
  // F(2x2)'s (measured: 3e-7 and 3e-6 of max |y| here; 1.2e-5 at 256 channels).
  TEST_CASE("conv2d Winograd in float stays within 1e-6 (tile 2) and 1e-5 (tile 4) of double") {
    Knobs k;
    ops::detail::conv_algorithm() = ops::detail::ConvAlgo::winograd;
    const auto xd = testing::random_tensor({2, 32, 9, 10}, 41);
    const auto wd = testing::random_tensor({24, 32, 3, 3}, 42, -0.1, 0.1);
    for (index_t tile : {2, 4}) {
      CAPTURE(tile);
      kernels::winograd::winograd_tile() = tile;
      Context<double> cd;
      const auto yd = ops::conv2d(cd.input(xd), cd.input(wd), nullptr, {1, 1}).value();
      Context<float> cf;
      const auto yf = ops::conv2d(cf.input(xd.cast<float>()), cf.input(wd.cast<float>()), nullptr, {1, 1}).value();
      const double scale = yd.array().abs().maxCoeff();
      double worst = 0;
      for (index_t i = 0; i < yd.numel(); ++i) worst = std::max(worst, std::abs(double(yf[i]) - yd[i]) / scale);
      CHECK(worst < (tile == 2 ? 1e-6 : 1e-5));
    }
  }

  TEST_CASE("conv2d Winograd tile rule: 4 from 8x8 outputs up, else 2, and a forced tile wins") {
    Knobs k;
    using kernels::winograd::tile_for;
    CHECK(tile_for(64, 80) == 4);
    CHECK(tile_for(8, 8) == 4);
    CHECK(tile_for(7, 100) == 2);
    CHECK(tile_for(100, 4) == 2);
    kernels::winograd::winograd_tile() = 2;
    CHECK(tile_for(64, 80) == 2);
    kernels::winograd::winograd_tile() = 4;
    CHECK(tile_for(3, 3) == 4);
  }

  TEST_CASE("conv2d automatic rule: Winograd only for 3x3 stride 1 with enough channels") {
    using ops::detail::ConvGeom;
    CHECK(ops::detail::use_winograd(ConvGeom{8, 64, 64, 80, 64, 3, 3, 1, 1, 64, 80}));
    CHECK_FALSE(ops::detail::use_winograd(ConvGeom{8, 64, 64, 80, 64, 3, 3, 2, 1, 32, 40}));
    CHECK_FALSE(ops::detail::use_winograd(ConvGeom{8, 3, 64, 80, 64, 3, 3, 1, 1, 64, 80}));
    CHECK_FALSE(ops::detail::use_winograd(ConvGeom{8, 64, 64, 80, 64, 1, 1, 1, 0, 64, 80}));
  }
}
