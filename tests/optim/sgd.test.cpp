#include <doctest/doctest.h>

#include <mssplace/optim/sgd.hpp>

#include "optim/optim_support.hpp"

using namespace mssplace;

TEST_SUITE("optim") {
  TEST_CASE("SGD matches torch.optim.SGD for 3 steps (plain, momentum + dampening + weight decay, nesterov)") {
    testing::TwoParams a, b, c;
    testing::init_two_params(a);
    testing::init_two_params(b);
    testing::init_two_params(c);
    optim::SGD<double> plain(a, {.lr = 0.1});
    testing::check_three_steps(a, plain, "sgd");
    optim::SGD<double> mom(b, {.lr = 0.1, .momentum = 0.9, .dampening = 0.1, .weight_decay = 1e-2});
    testing::check_three_steps(b, mom, "sgd_momentum");
    optim::SGD<double> nes(c, {.lr = 0.05, .momentum = 0.8, .nesterov = true});
    testing::check_three_steps(c, nes, "sgd_nesterov");
    std::vector<std::string> names;
    mom.visit_state([&](std::string_view n, Tensor<double>&) { names.emplace_back(n); });
    CHECK(names == std::vector<std::string>{"w.momentum_buffer", "b.momentum_buffer"});
  }
  TEST_CASE("SGD option checks") {
    testing::TwoParams m;
    CHECK_THROWS_AS(optim::SGD<double>(m, {.lr = -0.1}), ValueError);
    CHECK_THROWS_AS(optim::SGD<double>(m, {.nesterov = true}), ValueError);
  }
}
