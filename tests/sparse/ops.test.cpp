#include <doctest/doctest.h>

#include <mssplace/autograd/gradcheck.hpp>
#include <mssplace/sparse/batch_norm.hpp>
#include <mssplace/sparse/channel_conv.hpp>
#include <mssplace/sparse/elementwise.hpp>
#include <mssplace/sparse/pooling.hpp>

#include "support/testing.hpp"

using namespace mssplace;
using sparse::SparseTensor;

namespace {
// Three samples of sizes 5, 2, 4 with interleaved rows and negative coordinates.
Tensor<std::int32_t> small_coords() {
  return Tensor<std::int32_t>::from({11, 4}, {2, -1, 0, 0,  0, -5, 3, 1,  1, 0, 0, 0,  0, -2, -2, -2,  2, 4, 4, 4,
                                              0, 7, -8, 0,  2, 0, -9, 1,  1, -1, -1, -1,  0, 1, 1, 1,  0, 2, 2, 2,
                                              2, 3, 3, -3});
}
}  // namespace

TEST_SUITE("sparse") {
  TEST_CASE("per-sample pooling is ordered by batch index and ignores row order") {
    Context<double> ctx;
    auto c = small_coords();
    auto f = testing::random_tensor({11, 3}, 1);
    auto x = sparse::make_sparse<3>(ctx, c, f);
    auto s = sparse::global_avg_pool(x).value();
    REQUIRE(s.shape() == Shape{3, 3});
    for (int b = 0; b < 3; ++b)
      for (int j = 0; j < 3; ++j) {
        double sum = 0;
        int n = 0;
        for (int r = 0; r < 11; ++r)
          if (c[r * 4] == b) sum += f[r * 3 + j], ++n;
        CHECK(s[b * 3 + j] == doctest::Approx(sum / n));
      }
    auto p = ctx.input(Tensor<double>::full({1}, 3.0));
    auto g = sparse::gem(x, p).value();
    for (int b = 0; b < 3; ++b)
      for (int j = 0; j < 3; ++j) {
        double sum = 0;
        int n = 0;
        for (int r = 0; r < 11; ++r)
          if (c[r * 4] == b) sum += std::pow(std::max(f[r * 3 + j], 1e-6), 3.0), ++n;
        CHECK(g[b * 3 + j] == doctest::Approx(std::pow(sum / n, 1.0 / 3.0)));
      }
    auto v = ctx.input(testing::random_tensor({3, 3}, 2));
    auto y = sparse::broadcast_mul(x, v).feats.value();
    for (int r = 0; r < 11; ++r)
      for (int j = 0; j < 3; ++j) CHECK(y[r * 3 + j] == doctest::Approx(f[r * 3 + j] * v.value()[c[r * 4] * 3 + j]));
  }

  TEST_CASE("per-sample op gradients (finite differences, double)") {
    auto mgr = std::make_shared<sparse::CoordinateManager<3>>(small_coords());
    using V = std::vector<Var<double>>;
    auto sp = [&](const Var<double>& f) { return SparseTensor<3, double>{f, mgr, 1}; };
    auto r1 = gradcheck([&](Context<double>&, const V& v) { return sparse::global_avg_pool(sp(v[0])); },
                        {testing::random_tensor({11, 3}, 3)});
    CHECK_MESSAGE(r1.ok, r1.report);
    auto r2 = gradcheck([&](Context<double>&, const V& v) { return sparse::broadcast_mul(sp(v[0]), v[1]).feats; },
                        {testing::random_tensor({11, 3}, 4), testing::random_tensor({3, 3}, 5)});
    CHECK_MESSAGE(r2.ok, r2.report);
    // GeM: mix of positive values and negatives (clamped), p learnable.
    auto r3 = gradcheck([&](Context<double>&, const V& v) { return sparse::gem(sp(v[0]), v[1]); },
                        {testing::random_tensor({11, 3}, 6, -0.5, 2.0), Tensor<double>::full({1}, 2.7)});
    CHECK_MESSAGE(r3.ok, r3.report);
    auto r4 = gradcheck([&](Context<double>&, const V& v) { return sparse::channel_conv1d(v[0], v[1]); },
                        {testing::random_tensor({3, 8}, 7), testing::random_tensor({1, 1, 5}, 8)});
    CHECK_MESSAGE(r4.ok, r4.report);
    auto r5 = gradcheck([&](Context<double>&, const V& v) { return sparse::relu(sp(v[0])).feats; },
                        {testing::random_tensor({11, 3}, 9)});
    CHECK_MESSAGE(r5.ok, r5.report);
    auto r6 = gradcheck([&](Context<double>&, const V& v) { return sparse::add(sp(v[0]), sp(v[1])).feats; },
                        {testing::random_tensor({11, 3}, 9), testing::random_tensor({11, 3}, 10)});
    CHECK_MESSAGE(r6.ok, r6.report);
  }

  TEST_CASE("sparse batch norm: statistics over all voxels of the batch, running estimates") {
    Context<double> ctx(Mode::train);
    auto c = small_coords();
    auto f = testing::random_tensor({11, 2}, 11, -2, 3);
    auto x = sparse::make_sparse<3>(ctx, c, f);
    auto w = ctx.input(Tensor<double>::from({2}, {1.5, -0.5}));
    auto b = ctx.input(Tensor<double>::from({2}, {0.1, 0.2}));
    auto rm = Tensor<double>::from({2}, {0.5, -0.5});
    auto rv = Tensor<double>::from({2}, {2.0, 0.5});
    auto y = sparse::batch_norm(x, w, b, rm, rv).feats.value();
    for (int j = 0; j < 2; ++j) {
      double m = 0, v = 0;
      for (int r = 0; r < 11; ++r) m += f[r * 2 + j] / 11;
      for (int r = 0; r < 11; ++r) v += (f[r * 2 + j] - m) * (f[r * 2 + j] - m) / 11;
      for (int r = 0; r < 11; ++r)
        CHECK(y[r * 2 + j] == doctest::Approx((f[r * 2 + j] - m) / std::sqrt(v + 1e-5) * w.value()[j] + b.value()[j]));
      CHECK(rm[j] == doctest::Approx(0.9 * (j ? -0.5 : 0.5) + 0.1 * m));
      CHECK(rv[j] == doctest::Approx(0.9 * (j ? 0.5 : 2.0) + 0.1 * v * 11 / 10));
    }
    ctx.set_mode(Mode::eval);
    auto ye = sparse::batch_norm(x, w, b, rm, rv).feats.value();
    CHECK(ye[3] == doctest::Approx((f[3] - rm[1]) / std::sqrt(rv[1] + 1e-5) * -0.5 + 0.2));

    using V = std::vector<Var<double>>;
    for (Mode mode : {Mode::train, Mode::eval}) {
      auto rm2 = Tensor<double>::from({2}, {0.5, -0.5});
      auto rv2 = Tensor<double>::from({2}, {2.0, 0.5});
      GradcheckOptions o;
      o.mode = mode;
      auto r = gradcheck([&](Context<double>&, const V& v) { return sparse::batch_norm_rows(v[0], v[1], v[2], rm2, rv2); },
                         {testing::random_tensor({11, 2}, 12), Tensor<double>::from({2}, {1.5, -0.5}),
                          Tensor<double>::from({2}, {0.1, 0.2})}, {}, o);
      CHECK_MESSAGE(r.ok, r.report);
    }
  }

  TEST_CASE("adding tensors on different maps is an error") {
    Context<float> ctx;
    auto x = sparse::make_sparse<3>(ctx, small_coords(), Tensor<float>({11, 2}));
    auto y = sparse::make_sparse<3>(ctx, small_coords(), Tensor<float>({11, 2}));
    CHECK_THROWS_AS(sparse::add(x, y), ValueError);
    CHECK_NOTHROW(sparse::add(x, x));
  }
}
