#include <doctest/doctest.h>

#include <mssplace/contracts/layer.hpp>
#include <mssplace/layers/activation.hpp>
#include <mssplace/layers/conv2d.hpp>
#include <mssplace/layers/gem.hpp>

using namespace mssplace;

namespace {
struct NoTypes {
  Var<float> forward(Context<float>&, const Var<float>& x) { return x; }
};
struct WrongReturn {
  using input_type = Var<float>;
  using output_type = Var<float>;
  Tensor<float> forward(Context<float>&, const Var<float>& x) { return x.value(); }
};
struct DoubleLayer {
  using input_type = Var<double>;
  using output_type = Var<double>;
  output_type forward(Context<double>&, const input_type& x) { return x; }
};
}  // namespace

TEST_SUITE("contracts") {
  TEST_CASE("layer concepts: one requirement each") {
    static_assert(Layer<Conv2d<3, 8>> && ChannelLayer<Conv2d<3, 8>> && HasParameters<Conv2d<3, 8>>);
    static_assert(Layer<ReLU<>> && !ChannelLayer<ReLU<>> && !HasParameters<ReLU<>>);
    static_assert(HasParameters<GeM<>> && HasOptions<GeM<>> && RngConstructible<GeM<>>);
    static_assert(!HasInputType<NoTypes> && !HasOutputType<NoTypes> && !Layer<NoTypes>);
    static_assert(HasInputType<WrongReturn> && !HasForward<WrongReturn> && !Layer<WrongReturn>);
    static_assert(Layer<DoubleLayer> && !HasOptions<DoubleLayer>);
    static_assert(std::is_same_v<scalar_of_t<DoubleLayer>, double>);
    static_assert(std::is_same_v<scalar_of_t<Var<double>>, double>);
    static_assert(std::is_same_v<scalar_of_t<Conv2d<1, 1, double>>, double>);
    static_assert(in_channels_of<Conv2d<3, 8>>() == 3 && out_channels_of<ReLU<>>() == -1);
    static_assert(std::is_same_v<options_of_t<DoubleLayer>, detail::NoOptions>);
    CHECK(true);
  }
}
