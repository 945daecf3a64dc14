#include <doctest/doctest.h>

#include <mssplace/autograd/gradcheck.hpp>
#include <mssplace/sparse/sparse_conv.hpp>

#include "support/testing.hpp"

using namespace mssplace;
using sparse::SparseTensor;

namespace {

// Rows of `got` (on map `m`) against golden coordinates/values (any row order).
template <class T>
double compare_by_coords(const SparseTensor<3, T>& got, const Tensor<std::int32_t>& coords, const Tensor<double>& want) {
  const auto& m = got.map();
  REQUIRE(m.size() == coords.dim(0));
  REQUIRE(got.channels() == want.dim(1));
  double worst = 0;
  const index_t C = want.dim(1);
  for (index_t r = 0; r < coords.dim(0); ++r) {
    const std::int32_t row = m.find(coords.data() + r * 4);
    REQUIRE(row >= 0);
    for (index_t j = 0; j < C; ++j) {
      const double a = double(got.feats.value()[row * C + j]), b = want[r * C + j];
      worst = std::max(worst, std::abs(a - b) / (1e-6 + std::abs(b)));
    }
  }
  return worst;
}

Tensor<std::int32_t> random_coords(int B, const std::vector<int>& sizes, int range, std::uint64_t seed) {
  Rng rng(seed);
  std::vector<std::int32_t> v;
  sparse::CoordinateMap<3> seen;
  for (int b = 0; b < B; ++b) {
    int n = 0;
    while (n < sizes[static_cast<std::size_t>(b)]) {
      std::array<std::int32_t, 4> c{b, int(rng.below(range)) - range / 2, int(rng.below(range)) - range / 2,
                                    int(rng.below(range)) - range / 2};
      if (!seen.insert(c).second) continue;
      v.insert(v.end(), c.begin(), c.end());
      ++n;
    }
  }
  // interleave samples: reverse pairs of rows
  const index_t N = static_cast<index_t>(v.size() / 4);
  for (index_t r = 0; r + 1 < N; r += 3)
    for (int a = 0; a < 4; ++a) std::swap(v[static_cast<std::size_t>(r * 4 + a)], v[static_cast<std::size_t>((N - 1 - r) * 4 + a)]);
  return Tensor<std::int32_t>::from(Shape{N, 4}, v);
}

}  // namespace

TEST_SUITE("sparse") {
  TEST_CASE("sparse conv matches the dense PyTorch reference (k3, k5, k2s2, k3 at stride 2, transposed)") {
    auto g = testing::golden("sparse_ops");
    const auto coords = g.get<std::int32_t>("coords");
    Context<double> ctx(Mode::eval);
    auto x = sparse::make_sparse<3>(ctx, coords, g.get<double>("feats"));
    auto w = [&](const char* n) { return ctx.input(g.get<double>(n)); };

    auto y3 = sparse::conv(x, w("w_k3"), {.kernel = 3});
    CHECK(y3.stride == 1);
    CHECK(testing::max_rel_diff(y3.feats.value(), g.get<double>("out_k3")) < 1e-9);
    auto y5 = sparse::conv(x, w("w_k5"), {.kernel = 5});
    CHECK(testing::max_rel_diff(y5.feats.value(), g.get<double>("out_k5")) < 1e-9);

    auto d = sparse::conv(x, w("w_k2"), {.kernel = 2, .stride = 2});
    CHECK(d.stride == 2);
    CHECK(compare_by_coords(d, g.get<std::int32_t>("down_coords"), g.get<double>("down_feats")) < 1e-9);
    auto dk3 = sparse::conv(d, w("w_k3b"), {.kernel = 3});
    CHECK(compare_by_coords(dk3, g.get<std::int32_t>("down_coords"), g.get<double>("down_k3")) < 1e-9);
    auto d2 = sparse::conv(d, w("w_k2b"), {.kernel = 2, .stride = 2});
    CHECK(d2.stride == 4);
    CHECK(compare_by_coords(d2, g.get<std::int32_t>("down2_coords"), g.get<double>("down2_feats")) < 1e-9);

    auto up = sparse::conv_transpose(d, w("w_t"), {.kernel = 2, .stride = 2});
    CHECK(up.stride == 1);
    CHECK(up.map().size() == x.map().size());
    // the existing map is reused: same rows in the same order as the input
    CHECK(testing::max_rel_diff(up.feats.value(), g.get<double>("up")) < 1e-9);
  }

  TEST_CASE("float32 conv agrees with the double golden values") {
    auto g = testing::golden("sparse_ops");
    Context<float> ctx(Mode::eval);
    auto x = sparse::make_sparse<3>(ctx, g.get<std::int32_t>("coords"), g.get<float>("feats"));
    auto y = sparse::conv(x, ctx.input(g.get<float>("w_k3")), {.kernel = 3});
    CHECK(testing::max_rel_diff(y.feats.value(), g.get<double>("out_k3"), 1e-4) < 1e-3);
  }

  TEST_CASE("strided output sites floor toward minus infinity") {
    Context<double> ctx;
    auto c = Tensor<std::int32_t>::from({4, 4}, {0, -3, -1, 0, 0, -4, 0, 1, 1, 3, 2, -2, 1, -1, -1, -1});
    auto x = sparse::make_sparse<3>(ctx, c, Tensor<double>::full({4, 1}, 1.0));
    auto y = sparse::conv(x, ctx.input(Tensor<double>::full({8, 1, 1}, 1.0)), {.kernel = 2, .stride = 2});
    const auto& m = y.map();
    CHECK(m.size() == 4);
    CHECK(m.find(std::array<std::int32_t, 4>{0, -4, -2, 0}) >= 0);   // (-3, -1, 0)
    CHECK(m.find(std::array<std::int32_t, 4>{0, -4, 0, 0}) >= 0);    // (-4, 0, 1)
    CHECK(m.find(std::array<std::int32_t, 4>{1, 2, 2, -2}) >= 0);    // (3, 2, -2)
    CHECK(m.find(std::array<std::int32_t, 4>{1, -2, -2, -2}) >= 0);  // (-1, -1, -1)
    CHECK(m.find(std::array<std::int32_t, 4>{0, -2, 0, 0}) < 0);     // what truncation toward 0 would give
    CHECK(sparse::floor_div(-3, 2) == -2);
    CHECK(sparse::floor_div(-4, 2) == -2);
    CHECK(sparse::floor_div(3, 2) == 1);
  }

  TEST_CASE("kernel maps are cached and reused across layers") {
    Context<float> ctx;
    auto c = random_coords(2, {300, 200}, 16, 3);
    auto x = sparse::make_sparse<3>(ctx, c, testing::random_tensor_f({c.dim(0), 4}, 4));
    auto w = ctx.input(testing::random_tensor_f({27, 4, 4}, 5));
    auto y = sparse::conv(sparse::conv(x, w), w);
    CHECK(x.manager->kernel_map_builds() == 1);
    CHECK(x.manager->kernel_map_hits() == 1);
    auto w2 = ctx.input(testing::random_tensor_f({8, 4, 4}, 6));
    auto d = sparse::conv(y, w2, {.kernel = 2, .stride = 2});
    auto d2 = sparse::conv(y, w2, {.kernel = 2, .stride = 2});
    CHECK(d.manager->num_maps() == 2);
    CHECK(x.manager->kernel_map_builds() == 2);
    CHECK(x.manager->kernel_map_hits() == 2);
    auto up = sparse::conv_transpose(d, ctx.input(testing::random_tensor_f({8, 4, 4}, 7)));
    CHECK(up.map().size() == x.map().size());
    CHECK(x.manager->num_maps() == 2);  // the transposed conv reused the stride-1 map
    (void)d2;
  }

  TEST_CASE("every fine site gets exactly one term from its parent in the transposed conv") {
    Context<double> ctx;
    auto c = random_coords(3, {50, 80, 20}, 12, 9);
    auto x = sparse::make_sparse<3>(ctx, c, Tensor<double>::full({c.dim(0), 1}, 1.0));
    x.manager->strided(1, 2);
    auto km = x.manager->kernel_map(2, 1, {2, 2, true});
    CHECK(km->total_pairs() == c.dim(0));
    CHECK(km->out_unique);
  }

  TEST_CASE("sparse conv gradients (finite differences, double)") {
    auto c = random_coords(3, {40, 25, 60}, 10, 11);
    const index_t N = c.dim(0);
    auto mgr = std::make_shared<sparse::CoordinateManager<3>>(c);
    mgr->strided(1, 2);
    const index_t M = mgr->map(2).size();
    using V = std::vector<Var<double>>;
    auto check = [&](int stride, index_t rows, auto f, Shape ws) {
      auto r = gradcheck([&](Context<double>&, const V& v) { return f(SparseTensor<3, double>{v[0], mgr, stride}, v[1]).feats; },
                         {testing::random_tensor({rows, 3}, 21), testing::random_tensor(ws, 22)});
      CHECK_MESSAGE(r.ok, r.report);
    };
    check(1, N, [](auto x, auto w) { return sparse::conv(x, w, {.kernel = 3}); }, {27, 3, 4});
    check(1, N, [](auto x, auto w) { return sparse::conv(x, w, {.kernel = 2, .stride = 2}); }, {8, 3, 4});
    check(2, M, [](auto x, auto w) { return sparse::conv_transpose(x, w, {.kernel = 2, .stride = 2}); }, {8, 3, 4});
    check(1, N, [](auto x, auto w) { return sparse::conv(x, w, {.kernel = 1}); }, {3, 4});
    check(2, M, [](auto x, auto w) { return sparse::conv(x, w, {.kernel = 3}); }, {27, 3, 2});
  }

  TEST_CASE("multi-bin accumulation equals the serial result") {
    // Large enough to use several bins (when the machine has >1 thread).
    auto c = random_coords(2, {2000, 1500}, 30, 13);
    auto run = [&](int threads) {
      set_num_threads(threads);
      Context<float> ctx(Mode::train);
      auto x = sparse::make_sparse<3>(ctx, c, testing::random_tensor_f({c.dim(0), 32}, 14), true);
      Param<float> w(Shape{27, 32, 32});
      w.value = testing::random_tensor_f({27, 32, 32}, 15);
      auto y = sparse::conv(x, ctx.param(w));
      ctx.backward(y.feats, testing::random_tensor_f(y.feats.shape(), 16));
      return std::make_tuple(y.feats.value().clone(), x.feats.grad().clone(), w.grad.clone());
    };
    const int nt = num_threads();
    auto [y1, gx1, gw1] = run(1);
    auto [y2, gx2, gw2] = run(std::max(2, nt));
    set_num_threads(nt);
    // float summation order only (a weight-gradient entry sums thousands of products,
    // so it is compared to the tensor's scale, not to its own, possibly cancelled, value)
    CHECK(testing::max_scaled_diff(y2, y1) < 1e-5);
    CHECK(testing::max_scaled_diff(gx2, gx1) < 1e-5);
    CHECK(testing::max_scaled_diff(gw2, gw1) < 1e-5);
  }

  TEST_CASE("kernel maps built from per-sample tables equal a brute-force search (interleaved samples)") {
    const auto c = random_coords(4, {300, 1, 200, 120}, 14, 17);  // sample 1: a single voxel
    sparse::CoordinateManager<3> mgr(c);
    mgr.strided(1, 2);
    auto check = [&](int in_s, int out_s, int kernel, bool same) {
      const auto& in = mgr.map(in_s);
      const auto& out = mgr.map(out_s);
      const auto km = sparse::build_kernel_map(in, out, kernel, in_s, same);
      REQUIRE(km.volume == sparse::kernel_volume(kernel, 3));
      for (int k = 0; k < km.volume; ++k) {
        const auto d = sparse::kernel_offset<3>(k, kernel, in_s);
        std::vector<std::pair<std::int32_t, std::int32_t>> want, got;
        for (index_t o = 0; o < out.size(); ++o) {
          std::array<std::int32_t, 4> q{out.row(o)[0], out.row(o)[1] + d[0], out.row(o)[2] + d[1], out.row(o)[3] + d[2]};
          const std::int32_t r = in.find(q);
          if (r >= 0) want.emplace_back(r, std::int32_t(o));
        }
        for (index_t i = 0; i < km.pairs(k); ++i) got.emplace_back(km.in(k)[i], km.out(k)[i]);
        std::sort(want.begin(), want.end());
        std::sort(got.begin(), got.end());
        CHECK_MESSAGE(got == want, "kernel ", kernel, " index ", k, " strides ", in_s, " -> ", out_s);
      }
    };
    check(1, 1, 3, true);
    check(1, 1, 5, true);
    check(2, 2, 3, true);
    check(1, 2, 3, false);
    check(1, 1, 2, true);  // even kernel on one map: not symmetric
  }

  TEST_CASE("bad kernel shapes are reported") {
    Context<float> ctx;
    auto c = random_coords(1, {10}, 8, 1);
    auto x = sparse::make_sparse<3>(ctx, c, Tensor<float>({10, 3}));
    CHECK_THROWS_AS(sparse::conv(x, ctx.input(Tensor<float>({27, 4, 4}))), ShapeError);
    CHECK_THROWS_AS(sparse::conv(x, ctx.input(Tensor<float>({27, 3, 4})), {.kernel = 1}), ShapeError);
  }
}
