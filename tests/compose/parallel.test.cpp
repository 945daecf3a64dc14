#include <doctest/doctest.h>

#include <mssplace/compose/parallel.hpp>
#include <mssplace/compose/sequential.hpp>
#include <mssplace/fusion/add.hpp>
#include <mssplace/layers.hpp>
#include <mssplace/ops/shape.hpp>

#include "layers/layer_golden.hpp"

using namespace mssplace;

namespace {
/// A fusion with a parameter: concatenate along features, then a Linear.
struct ConcatLinear {
  using output_type = Var<float>;
  struct Options {};
  explicit ConcatLinear(Rng& rng, Options = {}) : proj(rng) {}
  output_type forward(Context<float>& ctx, const std::vector<Var<float>>& xs) {
    return proj.forward(ctx, ops::concat(xs, 1));
  }
  template <class V>
  void visit_parameters(V& v) {
    visit_child(v, "proj", proj);
  }
  Linear<6, 2> proj;
};
}  // namespace

TEST_SUITE("compose") {
  TEST_CASE("Parallel feeds every branch the same input and sums their outputs (Add)") {
    using Net = Parallel<Add<>, Linear<4, 3>, Sequential<Linear<4, 3>, ReLU<>>, Named<"skip", Linear<4, 3>>>;
    Rng rng(1);
    Net net(rng, {.branches = {{}, {}, {.bias = false}}});
    CHECK(testing::state_dict_keys(net) == std::vector<std::string>{"0.weight", "0.bias", "1.0.weight", "1.0.bias",
                                                                     "skip.weight"});
    Context<float> ctx;
    auto x = ctx.input(testing::random_tensor_f({5, 4}, 2));
    auto y = net.forward(ctx, x);
    auto a = net.get<0>().forward(ctx, x), b = net.get<1>().forward(ctx, x), c = net.get<2>().forward(ctx, x);
    for (index_t i = 0; i < y.value().numel(); ++i)
      CHECK(y.value()[i] == doctest::Approx(a.value()[i] + b.value()[i] + c.value()[i]));
    static_assert(Layer<Net> && Fusion<Add<>, Var<float>>);
  }
  TEST_CASE("Parallel with a parametrised fusion visits it under \"fusion\" and backpropagates into all branches") {
    Rng rng(1);
    Parallel<ConcatLinear, Linear<4, 3>, Linear<4, 3>> net(rng);
    CHECK(testing::state_dict_keys(net) == std::vector<std::string>{"0.weight", "0.bias", "1.weight", "1.bias",
                                                                     "fusion.proj.weight", "fusion.proj.bias"});
    Context<float> ctx(Mode::train);
    auto x = ctx.input(testing::random_tensor_f({2, 4}, 3), true);
    auto y = net.forward(ctx, x);
    CHECK(y.shape() == Shape{2, 2});
    ctx.backward(ops::sum_all(y));
    CHECK(net.get<0>().weight.grad.array().abs().sum() > 0);
    CHECK(net.get<1>().weight.grad.array().abs().sum() > 0);
    CHECK(net.fusion.proj.weight.grad.array().abs().sum() > 0);
  }
}
