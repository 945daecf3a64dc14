#include <doctest/doctest.h>

#include <mssplace/autograd/gradcheck.hpp>
#include <mssplace/ops/elementwise.hpp>
#include <mssplace/ops/linear.hpp>

#include "ops/dense_golden.hpp"
#include "support/testing.hpp"

using namespace mssplace;

TEST_SUITE("ops") {
  TEST_CASE("elementwise forward") {
    Context<float> ctx;
    auto a = ctx.input(Tensor<float>::from({2, 2}, {1, 2, 3, 4}));
    auto b = ctx.input(Tensor<float>::from({2, 2}, {5, 6, 7, 8}));
    CHECK(ops::add(a, b).value().to_vector() == std::vector<float>{6, 8, 10, 12});
    CHECK(ops::sub(a, b).value().to_vector() == std::vector<float>{-4, -4, -4, -4});
    CHECK(ops::mul(a, b).value().to_vector() == std::vector<float>{5, 12, 21, 32});
    CHECK(ops::scale(a, 2.0f).value().to_vector() == std::vector<float>{2, 4, 6, 8});
    CHECK(ops::sum<float>({a, b, a}).value().to_vector() == std::vector<float>{7, 10, 13, 16});
    CHECK(ops::sum_all(a).item() == 10.0f);
    CHECK(ops::mean_all(a).item() == 2.5f);
    auto c = ctx.input(Tensor<float>({3, 2}));
    CHECK_THROWS_AS(ops::add(a, c), ShapeError);
  }
  TEST_CASE("elementwise gradients (finite differences, double)") {
    auto x = testing::random_tensor({3, 4}, 1);
    auto y = testing::random_tensor({3, 4}, 2);
    using V = std::vector<Var<double>>;
    auto check = [&](auto f) {
      auto r = gradcheck([&](Context<double>&, const V& v) { return f(v); }, {x, y});
      CHECK_MESSAGE(r.ok, r.report);
      CHECK(r.max_rel_error < 1e-6);
    };
    check([](const V& v) { return ops::add(v[0], v[1]); });
    check([](const V& v) { return ops::sub(v[0], v[1]); });
    check([](const V& v) { return ops::mul(v[0], v[1]); });
    check([](const V& v) { return ops::scale(v[0], 3.0); });
    check([](const V& v) { return ops::sum<double>({v[0], v[1], v[0]}); });
    check([](const V& v) { return ops::mean_all(ops::mul(v[0], v[0])); });
    check([](const V& v) { return ops::sum_all(v[1]); });
    check([](const V& v) { return ops::maximum<double>({v[0], v[1]}); });
    check([](const V& v) { return ops::maximum<double>({ops::scale(v[1], -1.0), v[0], v[1]}); });
  }
  TEST_CASE("maximum of a list: the first maximum takes the gradient, golden against torch.stack(..).max(0)") {
    Context<float> ctx(Mode::train);
    auto a = ctx.input(Tensor<float>::from({4}, {1, 5, 2, 7}), true);
    auto b = ctx.input(Tensor<float>::from({4}, {3, 5, 0, 8}), true);
    auto m = ops::maximum<float>({a, b});
    CHECK(m.value().to_vector() == std::vector<float>{3, 5, 2, 8});
    ctx.backward(ops::sum_all(ops::mul(m, ctx.input(Tensor<float>::from({4}, {1, 2, 3, 4})))));
    CHECK(a.grad().to_vector() == std::vector<float>{0, 2, 3, 0});  // the tie at 5 goes to a, the first
    CHECK(b.grad().to_vector() == std::vector<float>{1, 0, 0, 4});
    CHECK(ops::maximum<float>({a}).value().to_vector() == a.value().to_vector());
    CHECK_THROWS_AS(ops::maximum<float>({}), ShapeError);
    CHECK_THROWS_AS(ops::maximum<float>({a, ctx.input(Tensor<float>({2, 2}))}), ShapeError);
    using testing::FloatVars;
    testing::check_dense_golden("maximum_3", 3, [](const FloatVars& x, const FloatVars&) { return FloatVars{ops::maximum(x)}; });
  }
  TEST_CASE("matmul and linear gradients") {
    using V = std::vector<Var<double>>;
    auto r1 = gradcheck([](Context<double>&, const V& v) { return ops::matmul(v[0], v[1]); },
                        {testing::random_tensor({3, 5}, 3), testing::random_tensor({5, 2}, 4)});
    CHECK_MESSAGE(r1.ok, r1.report);
    auto r2 = gradcheck([](Context<double>&, const V& v) { return ops::linear(v[0], v[1], &v[2]); },
                        {testing::random_tensor({4, 5}, 5), testing::random_tensor({3, 5}, 6),
                         testing::random_tensor({3}, 7)});
    CHECK_MESSAGE(r2.ok, r2.report);
    Context<float> ctx;
    auto x = ctx.input(Tensor<float>({4, 5}));
    auto w = ctx.input(Tensor<float>({3, 6}));
    CHECK_THROWS_AS(ops::linear(x, w), ShapeError);
  }
  TEST_CASE("a value used twice accumulates both gradients") {
    Context<double> ctx(Mode::train);
    auto x = ctx.input(Tensor<double>::from({2}, {1.0, 2.0}), true);
    auto y = ops::sum_all(ops::mul(x, x));  // d/dx = 2x
    ctx.backward(y);
    CHECK(x.grad()[0] == doctest::Approx(2.0));
    CHECK(x.grad()[1] == doctest::Approx(4.0));
  }
  TEST_CASE("no-grad guard records no backward") {
    Context<float> ctx(Mode::train);
    auto x = ctx.input(Tensor<float>::full({2}, 1.0f), true);
    NoGradGuard<float> g(ctx);
    auto y = ops::sum_all(x);
    CHECK_FALSE(y.requires_grad());
    CHECK_THROWS_AS(ctx.backward(y), Error);
  }
}
