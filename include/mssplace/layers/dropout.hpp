#pragma once
// Dropout<T>: inverted dropout (nn.Dropout). Train mode keeps each element
// with probability 1 - p (mask from ctx.rng()) and scales by 1/(1 - p); eval
// mode is the identity. Any shape; channel-agnostic; no parameters.
#include "mssplace/autograd/context.hpp"
#include "mssplace/ops/dropout.hpp"

namespace mssplace {

template <class T = float>
struct Dropout {
  using scalar_type = T;
  using input_type = Var<T>;
  using output_type = Var<T>;
  struct Options {
    double p = 0.5;  ///< drop probability in [0, 1]
  };
  explicit Dropout(Rng&, Options o = {}) : opt(o) {
    MSSPLACE_CHECK(opt.p >= 0.0 && opt.p <= 1.0, ValueError, "Dropout: p must be in [0, 1], got ", opt.p);
  }
  output_type forward(Context<T>&, const input_type& x) { return ops::dropout(x, opt.p); }
  Options opt;
};

}  // namespace mssplace
