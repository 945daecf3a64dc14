#include <doctest/doctest.h>

#include <mssplace/compose/sequential.hpp>
#include <mssplace/layers/activation.hpp>
#include <mssplace/layers/linear.hpp>
#include <mssplace/ops/elementwise.hpp>
#include <mssplace/optim/adam.hpp>

#include "optim/optim_support.hpp"

using namespace mssplace;

TEST_SUITE("optim") {
  TEST_CASE("Adam matches torch.optim.Adam for 3 steps (default betas, and with coupled weight decay)") {
    testing::TwoParams m;
    testing::init_two_params(m);
    optim::Adam<double> adam(m, {.lr = 1e-2});
    CHECK(adam.parameters().size() == 2);  // the buffer is skipped
    CHECK(adam.parameters()[0].name == "w");
    CHECK(adam.parameters()[1].name == "b");
    testing::check_three_steps(m, adam, "adam");
    CHECK(adam.step_count() == 3);
    std::vector<std::string> names;
    adam.visit_state([&](std::string_view n, Tensor<double>& t) {
      names.emplace_back(n);
      if (n == "w.exp_avg")
        CHECK(testing::max_rel_diff(t, testing::optim_golden().get<double>("adam:w.exp_avg"), 1e-12) < 1e-10);
      if (n == "w.exp_avg_sq")
        CHECK(testing::max_rel_diff(t, testing::optim_golden().get<double>("adam:w.exp_avg_sq"), 1e-12) < 1e-10);
    });
    CHECK(names == std::vector<std::string>{"w.exp_avg", "w.exp_avg_sq", "b.exp_avg", "b.exp_avg_sq"});

    testing::TwoParams m2;
    testing::init_two_params(m2);
    optim::Adam<double> wd(m2, {.lr = 1e-3, .beta1 = 0.8, .beta2 = 0.99, .eps = 1e-6, .weight_decay = 0.1});
    testing::check_three_steps(m2, wd, "adam_wd");
  }
  TEST_CASE("Adam rejects bad options, zero_grad clears gradients") {
    testing::TwoParams m;
    CHECK_THROWS_AS(optim::Adam<double>(m, {.lr = -1}), ValueError);
    CHECK_THROWS_AS(optim::Adam<double>(m, {.beta1 = 1.0}), ValueError);
    optim::Adam<double> adam(m);
    m.w.grad.fill(1.0);
    adam.zero_grad();
    CHECK(m.w.grad.array().abs().maxCoeff() == 0.0);
  }
  TEST_CASE("an MLP learns a toy task with Adam (XOR of signs, MSE on +-1 targets)") {
    Rng rng(42);
    Sequential<Linear<2, 32>, ReLU<>, Linear<32, 1>> net(rng);
    const index_t n = 64;
    Tensor<float> x = Tensor<float>::empty({n, 2}), t = Tensor<float>::empty({n, 1});
    Rng data(7);
    for (index_t i = 0; i < n; ++i) {
      x.at(i, 0) = float(data.uniform(-1, 1));
      x.at(i, 1) = float(data.uniform(-1, 1));
      t.at(i, 0) = x.at(i, 0) * x.at(i, 1) > 0 ? 1.0f : -1.0f;
    }
    optim::Adam<float> adam(net, {.lr = 1e-2});
    auto loss_and_acc = [&](bool step, double& acc) {
      Context<float> ctx(Mode::train);
      auto y = net.forward(ctx, ctx.input(x));
      auto d = ops::sub(y, ctx.input(t));
      auto loss = ops::mean_all(ops::mul(d, d));
      index_t right = 0;
      for (index_t i = 0; i < n; ++i) right += (y.value()[i] > 0) == (t[i] > 0);
      acc = double(right) / double(n);
      if (step) {
        adam.zero_grad();
        ctx.backward(loss);
        adam.step();
      }
      return double(loss.item());
    };
    double acc0 = 0, acc = 0;
    const double first = loss_and_acc(false, acc0);
    for (int it = 0; it < 500; ++it) loss_and_acc(true, acc);
    const double last = loss_and_acc(false, acc);
    MESSAGE("toy MLP: loss " << first << " -> " << last << ", accuracy " << acc0 << " -> " << acc);
    CHECK(last < 0.1 * first);
    CHECK(acc >= 0.98);
  }
}
