#pragma once
// MLPFusion<In, Out, T>: Concat followed by OPR's MLP (the `*_mlp-full` /
// `*_mlp-half` ablations; configs: nn.Sequential(Concat(), MLP(in_features=512,
// out_features=512 | 256))):
//   concat(xs) [B, In] -> Linear In->In -> GELU -> Dropout(drop) -> Linear In->Out -> Dropout(drop)
// State-dict names as that nn.Sequential: "1.fc1.weight", "1.fc1.bias", "1.fc2.weight", "1.fc2.bias".
// MLPFusionFull<In> (Out = In) and MLPFusionHalf<In> (Out = In / 2) are the two variants.
#include <vector>

#include "mssplace/autograd/context.hpp"
#include "mssplace/fusion/concat.hpp"
#include "mssplace/layers/mlp.hpp"

namespace mssplace {

template <int In, int Out, class T = float>
struct MLPFusion {
  using scalar_type = T;
  using output_type = Var<T>;
  using Options = typename MLP<In, In, Out, T>::Options;  ///< act (GELU), bias, drop (0 in OPR's fusion)

  explicit MLPFusion(Rng& rng, Options o = {}) : mlp(rng, o) {}

  /// xs: tensors [B, D_k] with sum D_k = In -> [B, Out].
  output_type forward(Context<T>& ctx, const std::vector<Var<T>>& xs) {
    Var<T> x = concat.forward(ctx, xs);
    MSSPLACE_CHECK(x.dim(1) == In, ShapeError, "MLPFusion<", In, ", ", Out, ">: the concatenated inputs have ",
                   x.dim(1), " features, expected ", In, " (n inputs x D)");
    return mlp.forward(ctx, x);
  }

  template <class V>
  void visit_parameters(V& v) {
    visit_child(v, "1", mlp);
  }
  static constexpr int out_dim(int, int) { return Out; }

  Concat<T> concat;
  MLP<In, In, Out, T> mlp;
};

/// "mlp-full": output width = concatenated width.
template <int In, class T = float>
struct MLPFusionFull : MLPFusion<In, In, T> {
  using MLPFusion<In, In, T>::MLPFusion;
};
/// "mlp-half": output width = half the concatenated width (512 -> 256 for two cameras).
template <int In, class T = float>
struct MLPFusionHalf : MLPFusion<In, In / 2, T> {
  static_assert(In % 2 == 0, "MLPFusionHalf<In>: In must be even");
  using MLPFusion<In, In / 2, T>::MLPFusion;
};

}  // namespace mssplace
