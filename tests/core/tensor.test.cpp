#include <doctest/doctest.h>

#include <mssplace/core/tensor.hpp>

using namespace mssplace;

TEST_SUITE("core") {
  TEST_CASE("tensor: shape, zero fill, alignment, views") {
    Tensor<float> t({2, 3, 4});
    CHECK(t.numel() == 24);
    CHECK(t.shape().str() == "[2, 3, 4]");
    CHECK(reinterpret_cast<std::uintptr_t>(t.data()) % 64 == 0);
    CHECK(t.array().abs().maxCoeff() == 0.0f);
    t.at(1, 2, 3) = 5.0f;
    CHECK(t[23] == 5.0f);
    CHECK(t.matrix().rows() == 2);
    CHECK(t.matrix().cols() == 12);
    auto r = t.reshape({6, 4});
    CHECK(r.same_storage(t));
    CHECK(r.at(5, 3) == 5.0f);
    auto c = t.clone();
    CHECK_FALSE(c.same_storage(t));
    CHECK(c[23] == 5.0f);
  }
  TEST_CASE("tensor: bad shapes throw ShapeError naming the problem") {
    Tensor<float> t({2, 3});
    CHECK_THROWS_AS(t.reshape({4, 2}), ShapeError);
    CHECK_THROWS_AS(t.at(2, 0), ShapeError);
    CHECK_THROWS_AS(t.at(0), ShapeError);
    CHECK_THROWS_AS(Tensor<float>::from({2, 2}, {1, 2, 3}), ShapeError);
    try {
      t.reshape({5});
    } catch (const ShapeError& e) {
      CHECK(std::string(e.what()).find("[2, 3]") != std::string::npos);
    }
  }
  TEST_CASE("buffer pool reuses freed blocks") {
    const float* first;
    {
      Tensor<float> a({1 << 20});
      first = a.data();
    }
    Tensor<float> b({1 << 20});
    CHECK(b.data() == first);
  }
}
