// gradcheck's own contract: it passes a correct backward, catches a slightly wrong one,
// and reports max_rel_error only over entries above the difference quotient's roundoff.
#include <doctest/doctest.h>

#include <mssplace/autograd/gradcheck.hpp>

#include "support/testing.hpp"

using namespace mssplace;

namespace {
// y = x^3 with a backward whose entries from `from` on are scaled by (1 + rel_bug): dy/dx = 3 x^2.
Var<double> cube(const Var<double>& x, double rel_bug, index_t from) {
  Tensor<double> out = Tensor<double>::empty(x.shape());
  out.array() = x.value().array().cube();
  return x.context().record("cube", std::move(out), {x}, [x, rel_bug, from](Context<double>& c, const Tensor<double>& g) {
    auto* gx = c.grad_sink(x);
    const auto& v = x.value();
    for (index_t i = 0; i < g.numel(); ++i) (*gx)[i] += 3 * v[i] * v[i] * g[i] * (i >= from ? 1 + rel_bug : 1.0);
  });
}

GradcheckResult check_cube(const Tensor<double>& x, double rel_bug, index_t from = 0) {
  return gradcheck([&](Context<double>&, const std::vector<Var<double>>& v) { return cube(v[0], rel_bug, from); },
                   {x});
}
}  // namespace

TEST_SUITE("autograd") {
  TEST_CASE("gradcheck passes a correct backward, to well under 1e-6 relative") {
    const auto r = check_cube(testing::random_tensor({4, 25}, 3), 0);
    CHECK_MESSAGE(r.ok, r.report);
    CHECK(r.checked == 100);
    CHECK(r.rel_checked > 50);
    CHECK(r.max_rel_error < 1e-7);
  }

  TEST_CASE("gradcheck catches a backward off by 1e-4 or by 3e-6 relative") {
    const auto x = testing::random_tensor({4, 25}, 3);
    for (double bug : {1e-4, 3e-6}) {
      CAPTURE(bug);
      const auto r = check_cube(x, bug);
      CHECK_FALSE(r.ok);
      CHECK(r.report.find("input 0 [") != std::string::npos);
      CHECK(r.max_rel_error > 0.9 * bug);
      CHECK(r.max_rel_error < 1.1 * bug);
    }
  }

  TEST_CASE("max_rel_error leaves out entries at the difference quotient's roundoff") {
    // Half the entries are ~1e-3: gradient ~3e-6, where the quotient's roundoff
    // (eps_machine * sum|out * R| / eps ~ 1e-9) would read as ~3e-4 relative error.
    auto x = testing::random_tensor({100}, 5, 0.5, 1.0);
    for (index_t i = 0; i < 50; ++i) x[i] *= 1e-3;
    const auto r = check_cube(x, 0);
    CHECK_MESSAGE(r.ok, r.report);
    CHECK(r.rel_floor > 1e-4);
    CHECK(r.rel_floor < 1e-1);
    CHECK(r.rel_checked > 25);
    CHECK(r.rel_checked <= 50);  // none of the small ones
    CHECK(r.max_rel_error < 1e-7);
    // A bug confined to the large entries is still seen at full size.
    const auto bad = check_cube(x, 1e-5, 50);
    CHECK_FALSE(bad.ok);
    CHECK(bad.max_rel_error > 0.9e-5);
  }
}
