#pragma once
// GeM<T>: generalised-mean pooling (Radenovic et al.; OPR src/opr/modules/gem.py):
//   [N, C, H, W] -> [N, C],  y = (mean_hw clamp(x, eps)^p)^(1/p)
// with one learnable exponent "p" of shape [1], initialised to 3.0.
// Channel-agnostic (the count passes through).
#include <string_view>

#include "mssplace/autograd/context.hpp"
#include "mssplace/ops/gem.hpp"

namespace mssplace {

template <class T = float>
struct GeM {
  using scalar_type = T;
  using input_type = Var<T>;
  using output_type = Var<T>;
  struct Options {
    double p = 3.0;     ///< initial exponent
    double eps = 1e-6;  ///< clamp floor before the power
    bool learn_p = true;
  };
  explicit GeM(Rng&, Options o = {}) : opt(o), p(Shape{1}, o.learn_p) { p.value[0] = static_cast<T>(opt.p); }

  /// x [N, C, H, W] -> [N, C].
  output_type forward(Context<T>& ctx, const input_type& x) { return ops::gem(x, ctx.param(p), opt.eps); }

  template <class V>
  void visit_parameters(V& v) {
    v(std::string_view("p"), p);
  }

  Options opt;
  Param<T> p;
};

}  // namespace mssplace
