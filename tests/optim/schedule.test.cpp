#include <doctest/doctest.h>

#include <mssplace/optim/adam.hpp>
#include <mssplace/optim/schedule.hpp>

#include "optim/optim_support.hpp"

using namespace mssplace;

TEST_SUITE("optim") {
  TEST_CASE("MultiStepLR({40, 60}, 0.1) gives torch's learning rates over 70 epochs") {
    testing::TwoParams m;
    optim::Adam<double> adam(m, {.lr = 1e-3});
    optim::MultiStepLR sched(adam, {40, 60}, 0.1);
    const auto lrs = testing::optim_golden().get<double>("multistep:lr");
    REQUIRE(lrs.numel() == 70);
    for (index_t e = 0; e < 70; ++e) {
      CHECK(adam.lr() == doctest::Approx(lrs[e]).epsilon(1e-12));
      CHECK(sched.lr_at(int(e)) == doctest::Approx(lrs[e]).epsilon(1e-12));
      sched.step();
    }
    CHECK(sched.epoch() == 70);
    sched.set_epoch(10);
    CHECK(adam.lr() == doctest::Approx(1e-3));
    CHECK_THROWS_AS(optim::MultiStepLR(adam, {60, 40}), ValueError);
  }
}
