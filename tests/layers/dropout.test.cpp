#include <doctest/doctest.h>

#include <mssplace/layers/dropout.hpp>

#include "layers/layer_golden.hpp"

using namespace mssplace;

TEST_SUITE("layers") {
  TEST_CASE("Dropout: identity in eval, Bernoulli mask scaled by 1/(1-p) in train") {
    Rng rng(1);
    Dropout<double> drop(rng, {.p = 0.25});
    auto x = Tensor<double>::full({100, 100}, 1.0);
    Context<double> eval(Mode::eval);
    auto ye = drop.forward(eval, eval.input(x));
    CHECK(ye.value().to_vector() == x.to_vector());
    Context<double> train(Mode::train, 11);
    auto xt = train.input(x, true);
    auto yt = drop.forward(train, xt);
    index_t kept = 0, bad = 0;
    for (index_t i = 0; i < x.numel(); ++i) {
      const double v = yt.value()[i];
      bad += !(v == 0.0 || std::abs(v - 1.0 / 0.75) < 1e-12);
      kept += v != 0.0;
    }
    CHECK(bad == 0);
    CHECK(std::abs(double(kept) / double(x.numel()) - 0.75) < 0.02);
    train.backward(yt);
    CHECK(xt.grad().to_vector() == yt.value().to_vector());  // dy/dx = mask
  }
  TEST_CASE("Dropout: same Context seed, same mask, p outside [0, 1] rejected") {
    Rng rng(1);
    Dropout<float> drop(rng);
    CHECK(drop.opt.p == 0.5);
    auto x = Tensor<float>::full({64}, 1.0f);
    Context<float> a(Mode::train, 3), b(Mode::train, 3);
    CHECK(drop.forward(a, a.input(x)).value().to_vector() == drop.forward(b, b.input(x)).value().to_vector());
    CHECK_THROWS_AS(Dropout<float>(rng, {.p = 1.5}), ValueError);
  }
}
