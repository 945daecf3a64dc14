#include <doctest/doctest.h>

#include <algorithm>
#include <utility>

#include <mssplace/compose/sequential.hpp>
#include <mssplace/layers.hpp>

#include "layers/layer_golden.hpp"

using namespace mssplace;

namespace {
// A tiny user layer: not a ChannelLayer, passes channels through.
struct Double {
  using input_type = Var<float>;
  using output_type = Var<float>;
  explicit Double(Rng&) {}
  output_type forward(Context<float>&, const input_type& x) { return ops::scale(x, 2.0f); }
};
}  // namespace

TEST_SUITE("compose") {
  TEST_CASE("Sequential runs its layers in order and names them like nn.Sequential") {
    using Net = Sequential<Linear<4, 8>, ReLU<>, Dropout<>, Linear<8, 2>>;
    Rng rng(1);
    Net net(rng, {}, {}, {.p = 0.1}, {.bias = false});
    CHECK(testing::state_dict_keys(net) == testing::golden_keys("sequential_mlp"));
    CHECK(net.get<2>().opt.p == 0.1);
    static_assert(Net::in_channels == 4 && Net::out_channels == 2 && Net::size == 4);
    static_assert(Layer<Net> && ChannelLayer<Net> && HasParameters<Net>);
    Context<float> ctx(Mode::eval);
    auto x = ctx.input(testing::random_tensor_f({3, 4}, 2));
    auto y = net.forward(ctx, x);
    auto ref = net.get<3>().forward(ctx, ops::relu(net.get<0>().forward(ctx, x)));
    CHECK(y.value().to_vector() == ref.value().to_vector());
  }
  TEST_CASE("Sequential draws initial weights layer by layer from one Rng") {
    Rng a(5), b(5);
    Sequential<Linear<3, 3>, Linear<3, 3>> net(a);
    Linear<3, 3> first(b), second(b);
    CHECK(net.get<0>().weight.value.to_vector() == first.weight.value.to_vector());
    CHECK(net.get<1>().weight.value.to_vector() == second.weight.value.to_vector());
  }
  TEST_CASE("channel counts are carried through channel-agnostic layers") {
    using Net = Sequential<ReLU<>, Conv2d<3, 16>, Double, GeM<>>;
    static_assert(Net::in_channels == 3 && Net::out_channels == 16);
    using Agnostic = Sequential<ReLU<>, Double>;
    static_assert(!ChannelLayer<Agnostic> && Layer<Agnostic>);
    static_assert(detail::channel_flow<Conv2d<3, 8>, ReLU<>, Conv2d<8, 4>>()[2] == 8);
    Rng rng(1);
    Net net(rng);
    Context<float> ctx;
    auto y = net.forward(ctx, ctx.input(Tensor<float>::full({2, 3, 4, 4}, 1.0f)));
    CHECK(y.shape() == Shape{2, 16});
  }
  TEST_CASE("Named children keep their names, nested Sequentials prefix theirs") {
    using Inner = Sequential<Linear<2, 2>, Named<"act", ReLU<>>, Named<"out", Linear<2, 2>>>;
    using Net = Sequential<Named<"first", Linear<2, 2>>, Inner, Named<"head", Inner>>;
    Rng rng(1);
    Net net(rng);
    CHECK(testing::state_dict_keys(net) ==
          std::vector<std::string>{"first.weight", "first.bias", "1.0.weight", "1.0.bias", "1.out.weight",
                                   "1.out.bias", "head.0.weight", "head.0.bias", "head.out.weight", "head.out.bias"});
    CHECK(parameter_count(net) == 5 * 6);
    // Nested options: a tuple per Sequential.
    Sequential<Inner, Linear<2, 1>> with_opts(rng, Inner::Options{{.bias = false}, {}, {.bias = false}}, {});
    CHECK(testing::state_dict_keys(with_opts) == std::vector<std::string>{"0.0.weight", "0.out.weight", "1.weight",
                                                                          "1.bias"});
  }
  TEST_CASE("BatchNorm then ReLU runs as one op with a tape and as written without one") {
    using Net = Sequential<Conv2d<2, 3>, BatchNorm2d<3>, ReLU<>, Conv2d<3, 2>, BatchNorm2d<2>>;
    Rng rng(4);
    Net net(rng, {.kernel = 3, .padding = 1}, {}, {}, {.kernel = 1}, {});
    const auto keys = testing::state_dict_keys(net);  // the pair keeps its indices
    CHECK(std::find(keys.begin(), keys.end(), "1.running_mean") != keys.end());
    CHECK(std::find(keys.begin(), keys.end(), "3.weight") != keys.end());
    const Tensor<float> x = testing::random_tensor_f({2, 2, 5, 5}, 7);
    const Tensor<float> r = testing::random_tensor_f({2, 2, 5, 5}, 8);
    // Each chain once in train mode, weights' gradients from sum(y * r).
    auto step = [&](bool by_hand, std::size_t& nodes) {
      zero_grad(net);
      Context<float> ctx(Mode::train);
      const Var<float> in = ctx.input(x, true);
      const std::size_t before = ctx.size();
      const Var<float> y = by_hand ? net.get<4>().forward(ctx, net.get<3>().forward(ctx, ops::relu(net.get<1>().forward(
                                         ctx, net.get<0>().forward(ctx, in)))))
                                   : net.forward(ctx, in);
      nodes = ctx.size() - before;
      ctx.backward(ops::sum_all(ops::mul(y, ctx.input(r))));
      return std::pair{y.value().to_vector(), net.get<0>().weight.grad.to_vector()};
    };
    std::size_t fused_nodes = 0, plain_nodes = 0;
    const auto [yf, gf] = step(false, fused_nodes);
    const auto [yp, gp] = step(true, plain_nodes);
    CHECK(plain_nodes == fused_nodes + 1);  // batch_norm_relu instead of batch_norm + relu
    REQUIRE(yf.size() == yp.size());
    for (std::size_t i = 0; i < yf.size(); ++i) CHECK(yf[i] == doctest::Approx(yp[i]).epsilon(1e-5));
    for (std::size_t i = 0; i < gf.size(); ++i) CHECK(gf[i] == doctest::Approx(gp[i]).epsilon(1e-4));
    // Eval without gradients: exactly the layers as written.
    Context<float> ev(Mode::eval);
    ev.set_grad_enabled(false);
    const Var<float> xe = ev.input(x);
    const auto ye = net.forward(ev, xe).value().to_vector();
    const auto yh = net.get<4>().forward(ev, net.get<3>().forward(ev, ops::relu(net.get<1>().forward(
                                                ev, net.get<0>().forward(ev, xe)))))
                        .value()
                        .to_vector();
    CHECK(ye == yh);
  }
}
