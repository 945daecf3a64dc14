#include <doctest/doctest.h>

#include <mssplace/compose/circular_wrap.hpp>
#include <mssplace/layers/gem.hpp>

#include "compose/blocks.hpp"
#include "layers/layer_golden.hpp"

using namespace mssplace;

namespace {
using Block = testing::DownBlock<2, 4, double>;  // 3x3 stride 2, then 3x3: each output column sees 7 input columns

/// x turned by s columns along W (column j moves to j + s mod W), as torch.roll(x, s, -1).
Var<double> roll(const Var<double>& x, index_t s) {
  const index_t W = x.dim(3);
  const auto parts = ops::split(x, {W - s, s}, 3);
  return ops::concat(std::vector<Var<double>>{parts[1], parts[0]}, 3);
}
}  // namespace

TEST_SUITE("compose") {
  TEST_CASE("CircularWrap over a BasicBlock matches the torch reference (train and eval)") {
    Rng rng(7);
    CircularWrap<Block> cw(rng, {.wrap = 2});
    CHECK(testing::state_dict_keys(cw) == testing::golden_keys("basic_block"));  // the wrap adds no parameter
    testing::check_layer_case(cw, "circular_wrap_2", Mode::train, 1e-9);
    testing::check_layer_case(cw, "circular_wrap_2_eval", Mode::eval, 1e-9);
  }
  TEST_CASE("CircularWrap: a shift of the columns by the stride shifts the output, so GeM is invariant") {
    Rng rng(8);
    CircularWrap<Block> cw(rng, {.wrap = 4});  // the margin (4) covers the receptive field's half width (3)
    Block plain(rng);
    GeM<double> gem(rng);
    Context<double> ctx(Mode::eval);
    const auto x = ctx.input(testing::random_tensor({2, 2, 5, 8}, 21));
    const auto y = cw.forward(ctx, x);
    CHECK(y.shape() == Shape{2, 4, 3, 4});
    const auto d = gem.forward(ctx, y);
    for (index_t s : {2, 4, 6}) {
      CAPTURE(s);
      const auto ys = cw.forward(ctx, roll(x, s));
      CHECK(testing::max_diff(ys.value(), roll(y, s / 2).value()) < 1e-12);
      CHECK(testing::max_diff(gem.forward(ctx, ys).value(), d.value()) < 1e-12);
    }
    // with zero padding at the border the same shift changes the descriptor
    const auto plain_d = [&](const Var<double>& in) { return gem.forward(ctx, plain.forward(ctx, in)).value(); };
    CHECK(testing::max_diff(plain_d(roll(x, 2)), plain_d(x)) > 1e-6);
  }
  TEST_CASE("CircularWrap with no wrap is the backbone itself, and bad wraps are refused") {
    Rng a(9), b(9);
    CircularWrap<Block> cw(a);
    Block plain(b);
    const auto x = testing::random_tensor({2, 2, 6, 5}, 23);
    Context<double> ctx(Mode::eval);
    CHECK(cw.forward(ctx, ctx.input(x)).value().to_vector() == plain.forward(ctx, ctx.input(x)).value().to_vector());
    Rng r(1);
    CHECK_THROWS_WITH_AS(CircularWrap<Block>(r, {.wrap = -1}), doctest::Contains(">= 0"), ValueError);
    CircularWrap<Block> wide(r, {.wrap = 9});
    CHECK_THROWS_WITH_AS(wide.forward(ctx, ctx.input(testing::random_tensor({1, 2, 6, 8}, 2))), doctest::Contains("wider"),
                         ShapeError);
    CircularWrap<Block> odd(r, {.wrap = 1});  // stride 2: 10 columns -> 5, one wrapped column is half an output column
    CHECK_THROWS_WITH_AS(odd.forward(ctx, ctx.input(testing::random_tensor({1, 2, 6, 8}, 3))),
                         doctest::Contains("multiple of 2"), ShapeError);
    CHECK_THROWS_AS(odd.forward(ctx, ctx.input(testing::random_tensor({2, 5}, 1))), ShapeError);
  }
}
