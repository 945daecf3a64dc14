#include <doctest/doctest.h>

#include <mssplace/optim/schedule.hpp>

#include "optim/optim_support.hpp"

using namespace mssplace;

TEST_SUITE("optim") {
  TEST_CASE("MultiStepLR({40, 60}, 0.1) gives torch's learning rates over 70 epochs") {
    const optim::MultiStepLR sched{{40, 60}, 0.1};
    const auto lrs = testing::optim_golden().get<double>("multistep:lr");  // torch's lr after 0, 1, ... 69 steps
    REQUIRE(lrs.numel() == 70);
    for (index_t e = 0; e < 70; ++e) CHECK(sched.lr(int(e) + 1, 1e-3) == doctest::Approx(lrs[e]).epsilon(1e-12));
  }

  TEST_CASE("MultiStepLR: the default is the trainer's schedule bit for bit (gamma multiplied out, not pow)") {
    const optim::MultiStepLR sched;  // {40, 60}, 0.1: what TrainerOptions defaults to
    for (double base : {1e-3, 3e-3, 1e-4})
      for (int e = 1; e <= 80; ++e) {
        const double want = e <= 40 ? base : e <= 60 ? base * 0.1 : base * 0.1 * 0.1;
        CHECK(sched.lr(e, base) == want);  // exact
      }
    // torch accepts milestones in any order and applies a repeated one twice
    CHECK(optim::MultiStepLR{{60, 40}, 0.1}.lr(70, 1e-3) == sched.lr(70, 1e-3));
    CHECK(optim::MultiStepLR{{5, 5}, 0.5}.lr(6, 1.0) == 0.25);
  }
}
