#pragma once
// MLP<In, Hidden, Out, T>: the 2-layer MLP of ViT / OPR (src/opr/modules/mlp.py):
//   fc1 (In -> Hidden) -> act -> drop1 -> fc2 (Hidden -> Out) -> drop2
// on [N, In] -> [N, Out]. State-dict names as in OPR: "fc1.weight",
// "fc1.bias", "fc2.weight", "fc2.bias". MSSPlace's text branch is
// MLP<512, 512, 256> with drop 0.5; the concat-MLP fusion uses drop 0.
#include <string_view>

#include "mssplace/autograd/context.hpp"
#include "mssplace/layers/linear.hpp"
#include "mssplace/ops/activation.hpp"
#include "mssplace/ops/dropout.hpp"

namespace mssplace {

enum class Activation { gelu, relu };

template <int In, int Hidden = In, int Out = In, class T = float>
struct MLP {
  using scalar_type = T;
  using input_type = Var<T>;
  using output_type = Var<T>;
  static constexpr int in_channels = In;
  static constexpr int out_channels = Out;

  struct Options {
    Activation act = Activation::gelu;
    bool bias = true;
    double drop = 0.0;  ///< dropout probability after the activation and after fc2
  };

  explicit MLP(Rng& rng, Options o = {}) : opt(o), fc1(rng, {.bias = o.bias}), fc2(rng, {.bias = o.bias}) {
    MSSPLACE_CHECK(opt.drop >= 0.0 && opt.drop <= 1.0, ValueError, "MLP: drop must be in [0, 1], got ", opt.drop);
  }

  /// x [N, In] -> [N, Out].
  output_type forward(Context<T>& ctx, const input_type& x) {
    Var<T> h = fc1.forward(ctx, x);
    h = opt.act == Activation::gelu ? ops::gelu(h) : ops::relu(h);
    h = ops::dropout(h, opt.drop);
    return ops::dropout(fc2.forward(ctx, h), opt.drop);
  }

  template <class V>
  void visit_parameters(V& v) {
    visit_child(v, "fc1", fc1);
    visit_child(v, "fc2", fc2);
  }

  Options opt;
  Linear<In, Hidden, T> fc1;
  Linear<Hidden, Out, T> fc2;
};

}  // namespace mssplace
