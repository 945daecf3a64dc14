#pragma once
// LayerNorm<D, T>: nn.LayerNorm(D) over the last dimension of [..., D], with
// "weight" (1) and "bias" (0) of shape [D]. Options: eps 1e-5.
#include <string_view>

#include "mssplace/autograd/context.hpp"
#include "mssplace/ops/layer_norm.hpp"

namespace mssplace {

template <int D, class T = float>
struct LayerNorm {
  static_assert(D > 0, "LayerNorm<D>: D must be positive");
  using scalar_type = T;
  using input_type = Var<T>;
  using output_type = Var<T>;
  struct Options {
    double eps = 1e-5;
  };
  explicit LayerNorm(Rng&, Options o = {}) : opt(o), weight(Shape{D}), bias(Shape{D}) { weight.value.fill(T(1)); }

  output_type forward(Context<T>& ctx, const input_type& x) {
    MSSPLACE_CHECK(x.shape().rank() >= 1 && x.shape().dim(-1) == D, ShapeError, "LayerNorm<", D, ">: input has shape ",
                   x.shape().str(), ", expected last dimension ", D);
    return ops::layer_norm(x, ctx.param(weight), ctx.param(bias), opt.eps);
  }

  template <class V>
  void visit_parameters(V& v) {
    v(std::string_view("weight"), weight);
    v(std::string_view("bias"), bias);
  }

  Options opt;
  Param<T> weight, bias;
};

}  // namespace mssplace
