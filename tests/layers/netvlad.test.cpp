#include <doctest/doctest.h>

#include <algorithm>
#include <mssplace/autograd/gradcheck.hpp>
#include <mssplace/layers/netvlad.hpp>
#include <sstream>

#include "layers/layer_golden.hpp"

using namespace mssplace;

namespace {
const io::SafeTensors& netvlad_golden() {
  static const io::SafeTensors g = testing::golden("netvlad");  // tools/golden/netvlad.py
  return g;
}
std::vector<std::string> torch_keys(const std::string& name) {
  std::vector<std::string> keys;
  std::istringstream is(netvlad_golden().metadata.at("keys:" + name));
  for (std::string line; std::getline(is, line);) keys.push_back(line);
  std::sort(keys.begin(), keys.end());
  return keys;
}
template <class L>
std::vector<std::string> sorted_keys(L& layer) {
  auto k = testing::state_dict_keys(layer);
  std::sort(k.begin(), k.end());
  return k;
}
}  // namespace

TEST_SUITE("layers") {
  TEST_CASE("NetVLAD matches the torch NetVLAD of OPR (forward, input and parameter gradients)") {
    Rng rng(1);
    NetVLAD<8, 4, double> v(rng);
    CHECK(sorted_keys(v) == torch_keys("netvlad"));
    testing::check_layer_case(v, "netvlad", Mode::train, 1e-10, netvlad_golden());
    NetVLAD<6, 3, double> v2(rng, {.normalize_input = false, .vladv2 = true, .projection = false});
    CHECK(sorted_keys(v2) == torch_keys("netvlad_v2_noproj"));
    testing::check_layer_case(v2, "netvlad_v2_noproj", Mode::train, 1e-10, netvlad_golden());
    NetVLAD<4, 5, double> v1(rng);
    testing::check_layer_case(v1, "netvlad_1x1", Mode::eval, 1e-10, netvlad_golden());
  }

  TEST_CASE("NetVLAD: OPR's names and shapes, output dimension, unit-norm VLAD vector, bad input") {
    Rng rng(2);
    NetVLAD<16, 8> v(rng);
    CHECK(v.conv.weight.shape() == Shape{8, 16, 1, 1});
    CHECK(v.centroids.shape() == Shape{8, 16});
    CHECK(v.out_projection->weight.shape() == Shape{16, 128});
    CHECK(v.dim() == 16);
    CHECK(parameter_count(v) == 8 * 16 + 8 * 16 + 128 * 16 + 16);
    for (index_t i = 0; i < v.centroids.value.numel(); ++i) {
      CHECK(v.centroids.value[i] >= 0.0f);
      CHECK(v.centroids.value[i] < 1.0f);
    }
    NetVLAD<16, 8> bare(rng, {.projection = false});
    CHECK(bare.dim() == 128);
    CHECK(testing::state_dict_keys(bare) == std::vector<std::string>{"conv.weight", "centroids"});
    Context<float> ctx(Mode::eval);
    const auto y = bare.forward(ctx, ctx.input(testing::random_tensor_f({3, 16, 4, 5}, 7)));
    REQUIRE(y.shape() == Shape{3, 128});
    for (index_t n = 0; n < 3; ++n) {
      double ss = 0, intra = 0;
      for (index_t k = 0; k < 128; ++k) ss += double(y.value().at(n, k)) * y.value().at(n, k);
      for (index_t k = 0; k < 16; ++k) intra += double(y.value().at(n, k)) * y.value().at(n, k);
      CHECK(ss == doctest::Approx(1.0).epsilon(1e-5));
      CHECK(intra == doctest::Approx(1.0 / 8).epsilon(1e-4));  // each cluster's block has norm 1/sqrt(K)
    }
    CHECK_THROWS_AS(bare.forward(ctx, ctx.input(testing::random_tensor_f({3, 15, 4, 5}, 7))), ShapeError);
    CHECK_THROWS_AS(bare.forward(ctx, ctx.input(testing::random_tensor_f({3, 16, 20}, 7))), ShapeError);
    CHECK_THROWS_AS(bare.forward(ctx, ctx.input(Tensor<float>(Shape{3, 16, 0, 5}))), ShapeError);
  }

  TEST_CASE("NetVLAD gradients (finite differences, double, through every parameter)") {
    Rng rng(3);
    for (bool proj : {true, false}) {
      CAPTURE(proj);
      NetVLAD<5, 3, double> v(rng, {.normalize_input = true, .vladv2 = true, .projection = proj});
      std::vector<Param<double>*> ps;
      for (auto& [k, p] : named_parameters<double>(v)) ps.push_back(p);
      auto r = gradcheck([&](Context<double>& ctx, const std::vector<Var<double>>& x) { return v.forward(ctx, x[0]); },
                         {testing::random_tensor({2, 5, 3, 2}, 11)}, ps);
      CHECK_MESSAGE(r.ok, r.report);
    }
  }
}
