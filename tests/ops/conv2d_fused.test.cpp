#include <doctest/doctest.h>

#include <mssplace/ops/activation.hpp>
#include <mssplace/ops/batch_norm.hpp>
#include <mssplace/ops/conv2d_fused.hpp>
#include <mssplace/ops/elementwise.hpp>

#include "support/testing.hpp"

using namespace mssplace;

TEST_SUITE("ops") {
  TEST_CASE("conv2d_bn_eval equals conv2d + eval batch_norm (+ residual) (+ relu)") {
    for (int stride : {1, 2}) {
      for (int variant = 0; variant < 4; ++variant) {  // bit 0: residual, bit 1: relu
        CAPTURE(stride);
        CAPTURE(variant);
        const bool with_res = variant & 1, relu = variant & 2;
        const index_t C = 20;  // >= winograd_min_channels: stride 1 takes the Winograd path
        const auto x = testing::random_tensor({2, C, 9, 7}, 51);
        const auto w = testing::random_tensor({C, C, 3, 3}, 52, -0.2, 0.2);
        const auto gamma = testing::random_tensor({C}, 53, 0.5, 1.5), beta = testing::random_tensor({C}, 54);
        const auto mean = testing::random_tensor({C}, 55), var = testing::random_tensor({C}, 56, 0.2, 2.0);
        Context<double> ctx(Mode::eval);
        NoGradGuard<double> ng(ctx);
        const auto xv = ctx.input(x);
        auto ref = ops::conv2d(xv, ctx.input(w), nullptr, {stride, 1});
        Tensor<double> rm = mean.clone(), rv = var.clone();
        ref = ops::batch_norm(ref, ctx.input(gamma), ctx.input(beta), rm, rv);
        const auto res = ctx.input(testing::random_tensor(ref.shape(), 57));
        if (with_res) ref = ops::add(ref, res);
        if (relu) ref = ops::relu(ref);
        const auto got = ops::conv2d_bn_eval(ctx, xv, w, gamma, beta, mean, var, with_res ? &res : nullptr, relu,
                                             {stride, 1});
        CHECK(testing::max_rel_diff(got.value(), ref.value(), 1e-9) < 1e-10);
      }
    }
  }

  TEST_CASE("conv2d_bn_eval refuses to run when a gradient is needed") {
    Context<double> ctx(Mode::train);
    const auto x = ctx.input(testing::random_tensor({1, 2, 4, 4}, 1), true);
    const Tensor<double> w = testing::random_tensor({2, 2, 3, 3}, 2), v = Tensor<double>::full({2}, 1.0);
    CHECK_THROWS_WITH_AS(ops::conv2d_bn_eval(ctx, x, w, v, v, v, v, nullptr, true, {1, 1}),
                         doctest::Contains("inference only"), Error);
  }
}

#include <mssplace/models/resnet.hpp>

namespace {
// Eval forward of a BasicBlock under NoGrad (folded path) against the same block with the tape on.
template <class Block>
void check_block_folds(std::uint64_t seed) {
  Rng rng(seed);
  Block block(rng);
  std::uint64_t s = seed;
  auto randomise_bn = [&](auto& bn) {  // non-trivial running statistics and affine
    bn.weight.value = testing::random_tensor(bn.weight.value.shape(), ++s, 0.5, 1.5);
    bn.bias.value = testing::random_tensor(bn.bias.value.shape(), ++s);
    bn.running_mean.value = testing::random_tensor(bn.running_mean.value.shape(), ++s);
    bn.running_var.value = testing::random_tensor(bn.running_var.value.shape(), ++s, 0.2, 2.0);
  };
  randomise_bn(block.bn1);
  randomise_bn(block.bn2);
  if constexpr (Block::has_downsample) randomise_bn(block.downsample.template get<1>());
  const auto x = testing::random_tensor({2, Block::in_channels, 9, 11}, ++s);
  Context<double> taped(Mode::eval);
  const auto want = block.forward(taped, taped.input(x)).value();
  Context<double> ctx(Mode::eval);
  NoGradGuard<double> ng(ctx);
  const auto got = block.forward(ctx, ctx.input(x)).value();
  REQUIRE(got.shape() == want.shape());
  CHECK(testing::max_rel_diff(got, want, 1e-9) < 1e-10);
}
}  // namespace

TEST_SUITE("ops") {
  TEST_CASE("ResNet BasicBlock: folded eval forward (NoGrad) equals the unfused one") {
    check_block_folds<BasicBlock<16, 16, 1, double>>(61);
    check_block_folds<BasicBlock<16, 32, 2, double>>(71);
    check_block_folds<BasicBlock<24, 32, 1, double>>(81);  // 1x1 downsample at stride 1
  }
}
