#pragma once
// Linear<In, Out, T>: y = x W^T + b, PyTorch nn.Linear. Input [N, In], output
// [N, Out] (or [..., In] -> [..., Out]: leading dims are flattened); parameters "weight" [Out, In] and (Options::bias) "bias" [Out],
// initialised U(+-1/sqrt(In)) like PyTorch. Options are fixed at construction.
#include <string_view>

#include "mssplace/autograd/context.hpp"
#include "mssplace/layers/init.hpp"
#include "mssplace/ops/linear.hpp"
#include "mssplace/ops/shape.hpp"

namespace mssplace {

template <int In, int Out, class T = float>
struct Linear {
  static_assert(In > 0 && Out > 0, "Linear<In, Out>: feature counts must be positive");
  using scalar_type = T;
  using input_type = Var<T>;
  using output_type = Var<T>;
  static constexpr int in_channels = In;
  static constexpr int out_channels = Out;

  struct Options {
    bool bias = true;  ///< learnable additive bias
  };

  explicit Linear(Rng& rng, Options o = {}) : opt(o), weight(Shape{Out, In}) {
    init::default_uniform(weight.value, rng, In);
    if (opt.bias) {
      bias = Param<T>(Shape{Out});
      init::default_uniform(bias.value, rng, In);
    }
  }

  /// x [N, In] -> [N, Out]; x [d0, .., In] -> [d0, .., Out].
  output_type forward(Context<T>& ctx, const input_type& x) {
    const Shape& s = x.shape();
    if (s.rank() > 2) {
      MSSPLACE_CHECK(s.dim(-1) == In, ShapeError, "Linear<", In, ", ", Out, ">: input has shape ", s.str(),
                     ", expected last dimension ", In);
      Shape os = s;
      os[os.rank() - 1] = Out;
      return ops::reshape(forward(ctx, ops::reshape(x, Shape{s.numel() / In, In})), os);
    }
    Var<T> w = ctx.param(weight);
    if (!opt.bias) return ops::linear(x, w);
    Var<T> b = ctx.param(bias);
    return ops::linear(x, w, &b);
  }

  template <class V>
  void visit_parameters(V& v) {
    v(std::string_view("weight"), weight);
    if (opt.bias) v(std::string_view("bias"), bias);
  }

  Options opt;
  Param<T> weight;
  Param<T> bias;  ///< undefined when !opt.bias
};

}  // namespace mssplace
