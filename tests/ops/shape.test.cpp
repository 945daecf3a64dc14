#include <doctest/doctest.h>

#include <mssplace/ops/shape.hpp>

#include "ops/dense_golden.hpp"

using namespace mssplace;
using V = std::vector<Var<double>>;
using testing::random_tensor;

TEST_SUITE("ops") {
  TEST_CASE("concat and stack forward") {
    Context<float> ctx;
    auto a = ctx.input(Tensor<float>::from({2, 2}, {1, 2, 3, 4}));
    auto b = ctx.input(Tensor<float>::from({2, 1}, {5, 6}));
    CHECK(ops::concat<float>({a, b}, 1).value().to_vector() == std::vector<float>{1, 2, 5, 3, 4, 6});
    CHECK(ops::concat<float>({a, b}, -1).shape() == Shape{2, 3});
    CHECK(ops::concat<float>({a, a}, 0).value().to_vector() == std::vector<float>{1, 2, 3, 4, 1, 2, 3, 4});
    auto s0 = ops::stack<float>({a, a}, 0);
    CHECK(s0.shape() == Shape{2, 2, 2});
    auto s2 = ops::stack<float>({a, a}, -1);
    CHECK(s2.shape() == Shape{2, 2, 2});
    CHECK(s2.value().to_vector() == std::vector<float>{1, 1, 2, 2, 3, 3, 4, 4});
    auto s1 = ops::stack<float>({a, a}, 1);
    CHECK(s1.value().to_vector() == std::vector<float>{1, 2, 1, 2, 3, 4, 3, 4});
    CHECK_THROWS_AS(ops::concat<float>({a, b}, 0), ShapeError);
    CHECK_THROWS_AS(ops::concat<float>({a, ctx.input(Tensor<float>({2, 2, 1}))}, 0), ShapeError);
    CHECK_THROWS_AS(ops::concat<float>({a, b}, 2), ShapeError);
    CHECK_THROWS_AS(ops::stack<float>({a, b}, 0), ShapeError);
    CHECK_THROWS_AS(ops::stack<float>({a, a}, 3), ShapeError);
    CHECK_THROWS_AS(ops::concat<float>({}, 0), ShapeError);
  }

  TEST_CASE("split, reshape, flatten, transpose forward") {
    Context<float> ctx;
    auto x = ctx.input(Tensor<float>::from({2, 3}, {1, 2, 3, 4, 5, 6}));
    auto parts = ops::split(x, {1, 2}, 1);
    REQUIRE(parts.size() == 2);
    CHECK(parts[0].value().to_vector() == std::vector<float>{1, 4});
    CHECK(parts[1].value().to_vector() == std::vector<float>{2, 3, 5, 6});
    auto rows = ops::split(x, {1, 0, 1}, -2);
    CHECK(rows[1].shape() == Shape{0, 3});
    CHECK(rows[2].value().to_vector() == std::vector<float>{4, 5, 6});
    CHECK_THROWS_AS(ops::split(x, {1, 1}, 1), ShapeError);
    auto t = ops::transpose(x, 0, 1);
    CHECK(t.shape() == Shape{3, 2});
    CHECK(t.value().to_vector() == std::vector<float>{1, 4, 2, 5, 3, 6});
    CHECK(ops::transpose(x, -1, 0).value().to_vector() == t.value().to_vector());
    CHECK(ops::transpose(x, 1, 1).value().to_vector() == x.value().to_vector());
    CHECK_THROWS_AS(ops::transpose(x, 0, 2), ShapeError);
    auto r = ops::reshape(x, {3, 2});
    CHECK(r.value().same_storage(x.value()));
    CHECK_THROWS_AS(ops::reshape(x, {4, 2}), ShapeError);
    auto y = ctx.input(Tensor<float>({2, 3, 4, 5}));
    CHECK(ops::flatten(y).shape() == Shape{2, 60});
    CHECK(ops::flatten(y, 2).shape() == Shape{2, 3, 20});
    CHECK(ops::flatten(y, -1).shape() == Shape{2, 3, 4, 5});
    CHECK(ops::flatten(y, 0).shape() == Shape{120});
    CHECK_THROWS_AS(ops::flatten(y, 4), ShapeError);
  }

  TEST_CASE("shape op gradients (finite differences, double)") {
    auto a = random_tensor({2, 3, 4}, 1), b = random_tensor({2, 5, 4}, 2), c = random_tensor({2, 3, 1}, 3);
    testing::expect_gradcheck([](const V& v) { return ops::concat<double>({v[0], v[1], v[0]}, 1); }, {a, b});
    testing::expect_gradcheck([](const V& v) { return ops::concat<double>({v[0], v[1]}, -1); }, {a, c});
    testing::expect_gradcheck([](const V& v) { return ops::concat<double>({v[0], v[1]}, 0); }, {a, a.clone()});
    for (int d : {0, 1, 2, 3, -1, -4}) {
      CAPTURE(d);
      testing::expect_gradcheck([d](const V& v) { return ops::stack<double>({v[0], v[1], v[0]}, d); },
                                {a, random_tensor({2, 3, 4}, 4)});
    }
    for (int d : {0, 1, -1}) {
      CAPTURE(d);
      // Sum of the pieces weighted differently: each piece's backward is checked.
      testing::expect_gradcheck(
          [d](const V& v) {
            auto p = ops::split(v[0], {1, 2, 1}, d);
            std::vector<Var<double>> w{p[0], ops::scale(p[1], 2.0), ops::scale(p[2], -3.0)};
            return ops::concat(w, d);
          },
          {random_tensor({4, 4, 4}, 5)});
    }
    testing::expect_gradcheck([](const V& v) { return ops::reshape(v[0], {4, 6}); }, {a});
    testing::expect_gradcheck([](const V& v) { return ops::flatten(v[0], 1); }, {a});
    for (auto [d0, d1] : std::vector<std::pair<int, int>>{{0, 1}, {1, 3}, {0, 3}, {-1, -2}, {2, 2}, {3, 0}}) {
      CAPTURE(d0);
      CAPTURE(d1);
      testing::expect_gradcheck([d0, d1](const V& v) { return ops::transpose(v[0], d0, d1); },
                                {random_tensor({2, 3, 4, 5}, 6)});
    }
    // a big transpose (parallel path)
    GradcheckOptions o;
    o.max_elems = 200;
    testing::expect_gradcheck([](const V& v) { return ops::transpose(v[0], 1, 2); },
                              {random_tensor({8, 64, 70}, 7)}, o);
  }

  TEST_CASE("rot90 turns the last two dims counter-clockwise, with gradients and torch.rot90 golden") {
    Context<float> ctx;
    // [[1 2 3], [4 5 6]] turned once: [[3 6], [2 5], [1 4]]
    auto x = ctx.input(Tensor<float>::from({1, 2, 3}, {1, 2, 3, 4, 5, 6}));
    CHECK(ops::rot90(x, 1).shape() == Shape{1, 3, 2});
    CHECK(ops::rot90(x, 1).value().to_vector() == std::vector<float>{3, 6, 2, 5, 1, 4});
    CHECK(ops::rot90(x, 2).value().to_vector() == std::vector<float>{6, 5, 4, 3, 2, 1});
    CHECK(ops::rot90(x, 3).value().to_vector() == std::vector<float>{4, 1, 5, 2, 6, 3});
    CHECK(ops::rot90(x, -1).value().to_vector() == ops::rot90(x, 3).value().to_vector());
    CHECK(ops::rot90(x, 4).value().to_vector() == x.value().to_vector());
    CHECK(ops::rot90(ops::rot90(x, 1), -1).value().to_vector() == x.value().to_vector());
    CHECK_THROWS_AS(ops::rot90(ctx.input(Tensor<float>({5})), 1), ShapeError);
    for (int k : {1, 2, 3, -1, 6}) {
      CAPTURE(k);
      testing::expect_gradcheck([k](const V& v) { return ops::rot90(v[0], k); }, {random_tensor({2, 3, 4, 5}, 11)});
    }
    GradcheckOptions o;  // the parallel path (>= 2^15 elements)
    o.max_elems = 200;
    testing::expect_gradcheck([](const V& v) { return ops::rot90(v[0], 1); }, {random_tensor({4, 16, 24, 24}, 12)}, o);
    using testing::FloatVars;
    testing::check_dense_golden("rot90_1", 1, [](const FloatVars& v, const FloatVars&) { return FloatVars{ops::rot90(v[0], 1)}; });
    testing::check_dense_golden("rot90_2", 1, [](const FloatVars& v, const FloatVars&) { return FloatVars{ops::rot90(v[0], 2)}; });
    testing::check_dense_golden("rot90_m1", 1, [](const FloatVars& v, const FloatVars&) { return FloatVars{ops::rot90(v[0], -1)}; });
  }

  TEST_CASE("shape ops match PyTorch (float32 golden)") {
    using testing::FloatVars;
    testing::check_dense_golden("concat_1", 2,
                                [](const FloatVars& x, const FloatVars&) { return FloatVars{ops::concat(x, 1)}; });
    testing::check_dense_golden("concat_last", 3,
                                [](const FloatVars& x, const FloatVars&) { return FloatVars{ops::concat(x, -1)}; });
    testing::check_dense_golden("stack_1", 3,
                                [](const FloatVars& x, const FloatVars&) { return FloatVars{ops::stack(x, 1)}; });
    testing::check_dense_golden("stack_last", 2,
                                [](const FloatVars& x, const FloatVars&) { return FloatVars{ops::stack(x, -1)}; });
    testing::check_dense_golden("split_1", 1,
                                [](const FloatVars& x, const FloatVars&) { return ops::split(x[0], {2, 3, 4}, 1); });
    testing::check_dense_golden(
        "transpose_1_3", 1, [](const FloatVars& x, const FloatVars&) { return FloatVars{ops::transpose(x[0], 1, 3)}; });
    testing::check_dense_golden("transpose_0_last", 1, [](const FloatVars& x, const FloatVars&) {
      return FloatVars{ops::transpose(x[0], 0, -1)};
    });
  }
}
