#include <doctest/doctest.h>

#include <mssplace/compose/repeat.hpp>
#include <mssplace/compose/sequential.hpp>
#include <mssplace/layers.hpp>

#include "layers/layer_golden.hpp"

using namespace mssplace;

TEST_SUITE("compose") {
  TEST_CASE("Repeat<N, Block> applies N independently initialised copies in order") {
    using Block = Sequential<Linear<3, 3>, GELU<>>;
    Rng rng(1);
    Repeat<3, Block> rep(rng);
    static_assert(Repeat<3, Block>::size() == 3 && Repeat<3, Block>::in_channels == 3);
    CHECK(rep[0].get<0>().weight.value.to_vector() != rep[1].get<0>().weight.value.to_vector());
    CHECK(testing::state_dict_keys(rep) == std::vector<std::string>{"0.0.weight", "0.0.bias", "1.0.weight",
                                                                    "1.0.bias", "2.0.weight", "2.0.bias"});
    Context<float> ctx;
    auto x = ctx.input(testing::random_tensor_f({2, 3}, 4));
    auto y = rep.forward(ctx, x);
    auto ref = rep[2].forward(ctx, rep[1].forward(ctx, rep[0].forward(ctx, x)));
    CHECK(y.value().to_vector() == ref.value().to_vector());
    int n = 0;
    for (auto& b : rep) n += int(b.get<0>().weight.value.numel());
    CHECK(n == 27);
  }
  TEST_CASE("Repeat passes one Options to every copy") {
    Rng rng(1);
    Repeat<2, Linear<4, 4>> rep(rng, {.bias = false});
    CHECK(testing::state_dict_keys(rep) == std::vector<std::string>{"0.weight", "1.weight"});
    Repeat<1, Linear<4, 2>> single(rng);  // N = 1 may change channels
    static_assert(decltype(single)::out_channels == 2);
  }
}
