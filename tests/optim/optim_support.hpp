#pragma once
// A two-parameter module plus a buffer, fed the fixed gradients of
// tools/golden/optim.py, for comparing optimizers with torch.optim.
#include <mssplace/autograd/param.hpp>
#include <string_view>

#include "support/testing.hpp"

namespace testing {

struct TwoParams {
  mssplace::Param<double> w{mssplace::Shape{3, 4}}, b{mssplace::Shape{4}};
  mssplace::Param<double> buf = mssplace::Param<double>::buffer(mssplace::Shape{2});
  template <class V>
  void visit_parameters(V& v) {
    v(std::string_view("w"), w);
    v(std::string_view("buffer"), buf);
    v(std::string_view("b"), b);
  }
};

inline const mssplace::io::SafeTensors& optim_golden() {
  static const mssplace::io::SafeTensors g = golden("optim");
  return g;
}

inline void init_two_params(TwoParams& m) {
  m.w.value = optim_golden().get<double>("w0");
  m.b.value = optim_golden().get<double>("b0");
  m.buf.value.fill(7.0);
}
inline void set_grads(TwoParams& m, int step) {
  m.w.grad = optim_golden().get<double>("g" + std::to_string(step) + ":w");
  m.b.grad = optim_golden().get<double>("g" + std::to_string(step) + ":b");
}

/// Runs 3 steps of opt over m, comparing with "<name>:step<s>:{w,b}".
template <class Opt>
void check_three_steps(TwoParams& m, Opt& opt, const std::string& name) {
  for (int s = 0; s < 3; ++s) {
    set_grads(m, s);
    opt.step();
    const std::string pre = name + ":step" + std::to_string(s) + ":";
    CHECK_MESSAGE(max_rel_diff(m.w.value, optim_golden().get<double>(pre + "w"), 1e-12) < 1e-10, name << " step " << s);
    CHECK_MESSAGE(max_rel_diff(m.b.value, optim_golden().get<double>(pre + "b"), 1e-12) < 1e-10, name << " step " << s);
  }
  CHECK(m.buf.value.to_vector() == std::vector<double>{7.0, 7.0});  // buffers untouched
}

}  // namespace testing
