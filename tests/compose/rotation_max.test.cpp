#include <doctest/doctest.h>

#include <mssplace/compose/rotation_max.hpp>
#include <mssplace/layers/gem.hpp>

#include "compose/blocks.hpp"
#include "layers/layer_golden.hpp"

using namespace mssplace;

namespace {
using Block = testing::DownBlock<2, 4, double>;
}  // namespace

TEST_SUITE("compose") {
  TEST_CASE("RotationMax over a BasicBlock matches the torch reference (train and eval, 4 and 2 turns)") {
    for (int R : {4, 2}) {
      CAPTURE(R);
      Rng rng(7);
      RotationMax<Block> rm(rng, {.rotations = R});
      CHECK(testing::state_dict_keys(rm) == testing::golden_keys("basic_block"));  // the turns add no parameter
      testing::check_layer_case(rm, "rotation_max_" + std::to_string(R), Mode::train, 1e-9);
      testing::check_layer_case(rm, "rotation_max_" + std::to_string(R) + "_eval", Mode::eval, 1e-9);
    }
  }
  TEST_CASE("RotationMax: turning the input turns the output, so a GeM descriptor is invariant") {
    Rng rng(8);
    RotationMax<Block> rm(rng, {.rotations = 4});
    GeM<double> gem(rng);
    const auto x = testing::random_tensor({2, 2, 9, 9}, 21);
    Context<double> ctx(Mode::eval);
    const auto in = ctx.input(x);
    const auto y = rm.forward(ctx, in);
    const auto d = gem.forward(ctx, y);
    for (int k : {1, 2, 3}) {
      CAPTURE(k);
      const auto yk = rm.forward(ctx, ops::rot90(in, k));
      CHECK(testing::max_diff(yk.value(), ops::rot90(y, k).value()) < 1e-12);
      CHECK(testing::max_diff(gem.forward(ctx, yk).value(), d.value()) < 1e-12);
    }
    RotationMax<Block> rm2(rng, {.rotations = 2});
    const auto x2 = ctx.input(testing::random_tensor({1, 2, 8, 6}, 22));  // two turns: any shape
    CHECK(testing::max_diff(rm2.forward(ctx, ops::rot90(x2, 2)).value(), ops::rot90(rm2.forward(ctx, x2), 2).value()) < 1e-12);
  }
  TEST_CASE("RotationMax with one turn is the backbone itself, and bad turns and shapes are refused") {
    Rng a(9), b(9);
    RotationMax<Block> rm(a);
    Block plain(b);
    const auto x = testing::random_tensor({2, 2, 6, 5}, 23);
    Context<double> ctx(Mode::eval);
    CHECK(rm.forward(ctx, ctx.input(x)).value().to_vector() == plain.forward(ctx, ctx.input(x)).value().to_vector());
    Rng r(1);
    CHECK_THROWS_WITH_AS(RotationMax<Block>(r, {.rotations = 3}), doctest::Contains("1, 2 or 4"), ValueError);
    RotationMax<Block> rm4(r, {.rotations = 4});
    CHECK_THROWS_WITH_AS(rm4.forward(ctx, ctx.input(x)), doctest::Contains("square"), ShapeError);
    CHECK_THROWS_AS(rm4.forward(ctx, ctx.input(testing::random_tensor({2, 5}, 1))), ShapeError);
  }
}
