// The tape keeps only values that need a gradient; everything else lives as
// long as its Vars (the eval-memory contract of autograd/context.hpp).
#include <doctest/doctest.h>

#include <mssplace/autograd/context.hpp>
#include <mssplace/ops/activation.hpp>
#include <mssplace/ops/elementwise.hpp>
#include <mssplace/ops/linear.hpp>

#include "support/testing.hpp"

using namespace mssplace;

TEST_SUITE("autograd") {
  TEST_CASE("no-grad forwards record nothing on the tape") {
    Context<float> ctx(Mode::eval);
    NoGradGuard<float> ng(ctx);
    Param<float> w({3, 4});
    w.value = testing::random_tensor_f({3, 4}, 1);
    auto x = ctx.input(testing::random_tensor_f({2, 4}, 2), true);  // requires_grad is moot under NoGrad
    auto y = ops::relu(ops::linear(x, ctx.param(w)));
    CHECK(ctx.size() == 0);
    CHECK_FALSE(y.on_tape());
    CHECK_FALSE(y.requires_grad());
    CHECK_FALSE(y.grad().defined());
    CHECK(y.shape() == Shape{2, 3});
    CHECK_THROWS_WITH_AS(ctx.backward(y), doctest::Contains("does not depend"), Error);
  }

  TEST_CASE("keeps_tape: false only in eval mode with gradients off (where inference-only fusions apply)") {
    Context<float> ctx(Mode::eval);
    CHECK(ctx.keeps_tape());  // eval, gradients on: a differentiable forward
    {
      NoGradGuard<float> ng(ctx);
      CHECK_FALSE(ctx.keeps_tape());
      ctx.set_mode(Mode::train);
      CHECK(ctx.keeps_tape());  // training without gradients still runs batch statistics on the taped path
      ctx.set_mode(Mode::eval);
    }
    CHECK(ctx.keeps_tape());
  }

  TEST_CASE("an activation off the tape is freed when its last Var dies") {
    Context<float> ctx(Mode::eval);
    NoGradGuard<float> ng(ctx);
    auto& pool = BufferPool::global();
    auto x = ctx.input(Tensor<float>::full({1 << 16}, 1.0f));  // 256 KiB: a cached size class
    std::size_t during = 0;
    {
      Var<float> h = ops::scale(x, 2.0f);
      CHECK(h.value()[0] == 2.0f);
      during = pool.cached_bytes();
    }
    // h's buffer went back to the pool: the tape did not keep it.
    CHECK(pool.cached_bytes() == during + (std::size_t{1} << 18));
    CHECK(ctx.size() == 0);
  }

  TEST_CASE("with gradients on, only values that need one are on the tape") {
    Context<double> ctx(Mode::train);
    Param<double> w({1, 2});
    w.value = Tensor<double>::from({1, 2}, {2.0, -1.0});
    auto frozen = Param<double>::buffer({1});
    auto x = ctx.input(Tensor<double>::from({1, 2}, {3.0, 4.0}));  // data: no gradient
    auto xs = ops::scale(x, 2.0);                                    // still no gradient: off the tape
    CHECK(ctx.size() == 0);
    auto wv = ctx.param(w);
    auto y = ops::linear(xs, wv);  // [1,1] = 2*6 - 8 = 4
    auto b = ctx.param(frozen);
    CHECK_FALSE(b.on_tape());
    auto loss = ops::sum_all(ops::mul(y, y));
    CHECK(ctx.size() == 4);  // param w, linear, mul, sum_all
    ctx.backward(loss);
    // d loss / d w = 2 y * xs = 8 * [6, 8]
    CHECK(w.grad.to_vector() == std::vector<double>{48.0, 64.0});
    CHECK_FALSE(x.grad().defined());
    CHECK(loss.item() == doctest::Approx(16.0));
  }

  TEST_CASE("clear() invalidates tape Vars but not values held off the tape") {
    Context<float> ctx(Mode::train);
    auto data = ctx.input(Tensor<float>::from({2}, {1.0f, 2.0f}));
    auto leaf = ctx.input(Tensor<float>::from({2}, {1.0f, 2.0f}), true);
    ctx.clear();
    CHECK(data.value().to_vector() == std::vector<float>{1.0f, 2.0f});
    CHECK_THROWS_WITH_AS(leaf.value(), doctest::Contains("after Context::clear()"), Error);
    Context<float> other;
    CHECK_THROWS_WITH_AS(other.value(data), doctest::Contains("different Context"), Error);
  }

  // Gradient plumbing (grad_add shares the first term, grad_slot hands out fresh
  // tensors, non-leaf gradients are released): the values must equal plain accumulation.
  TEST_CASE("a passed-on gradient is shared, then copied before another term is added") {
    Context<double> ctx(Mode::train);
    auto x = ctx.input(Tensor<double>::from({3}, {1.0, -2.0, 3.0}), true);
    auto y = ctx.input(Tensor<double>::from({3}, {0.5, 0.5, 0.5}), true);
    // s = x + y: both leaves get s's gradient without a copy (one storage); x is also used
    // by relu, recorded earlier, so its term arrives later and must not leak into y's.
    auto r = ops::relu(x);
    auto s = ops::add(x, y);
    auto loss = ops::sum_all(ops::add(ops::mul(s, s), r));
    ctx.backward(loss);
    // d/dx = 2 s + [x > 0], d/dy = 2 s
    CHECK(x.grad().to_vector() == std::vector<double>{4.0, -3.0, 8.0});
    CHECK(y.grad().to_vector() == std::vector<double>{3.0, -3.0, 7.0});
  }

  TEST_CASE("a value used twice in one op (x + x) gets both terms") {
    Context<double> ctx(Mode::train);
    auto x = ctx.input(Tensor<double>::from({2}, {1.0, 2.0}), true);
    ctx.backward(ops::sum_all(ops::add(x, x)));
    CHECK(x.grad().to_vector() == std::vector<double>{2.0, 2.0});
    Context<double> c2(Mode::train);
    auto z = c2.input(Tensor<double>::from({2}, {1.0, -2.0}), true);
    c2.backward(ops::sum_all(ops::sum(std::vector<Var<double>>{ops::relu(z), ops::relu(z), z})));  // fresh slot, then added terms
    CHECK(z.grad().to_vector() == std::vector<double>{3.0, 1.0});
  }

  TEST_CASE("only leaves keep their gradient after backward (non-leaf gradients are released)") {
    Context<double> ctx(Mode::train);
    Param<double> w(Shape{2});
    w.value = Tensor<double>::from({2}, {1.0, -1.0});
    auto x = ctx.input(Tensor<double>::from({2}, {2.0, 3.0}), true);
    auto h = ops::mul(x, ctx.param(w));
    auto r = ops::relu(h);
    ctx.backward(ops::sum_all(r));
    CHECK(x.grad().to_vector() == std::vector<double>{1.0, 0.0});
    CHECK(w.grad.to_vector() == std::vector<double>{2.0, 0.0});
    CHECK_FALSE(h.grad().defined());
    CHECK_FALSE(r.grad().defined());
    CHECK(r.value().to_vector() == std::vector<double>{2.0, 0.0});  // values stay readable
  }
}
