#include <doctest/doctest.h>

#include <mssplace/contracts/layer.hpp>
#include <mssplace/layers/activation.hpp>

#include "layers/layer_golden.hpp"

using namespace mssplace;

TEST_SUITE("layers") {
  TEST_CASE("ReLU, GELU (exact erf) and Sigmoid match torch") {
    Rng rng(1);
    ReLU<double> relu(rng);
    testing::check_layer_case(relu, "relu", Mode::train);
    GELU<double> gelu(rng);
    testing::check_layer_case(gelu, "gelu", Mode::train);
    Sigmoid<double> sig(rng);
    testing::check_layer_case(sig, "sigmoid", Mode::train);
  }
  TEST_CASE("activations are channel-agnostic, parameter-free layers") {
    static_assert(Layer<ReLU<>> && Layer<GELU<double>> && Layer<Sigmoid<>>);
    static_assert(!ChannelLayer<ReLU<>>);
    static_assert(!HasParameters<GELU<>>);
    ReLU<> r;
    CHECK(parameter_count(r) == 0);
  }
}
