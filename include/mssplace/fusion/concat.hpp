#pragma once
// Concat<T>: concatenation of [B, D_k] descriptors along dim 1, in the given
// order (OPR src/opr/modules/fusion.py `Concat`): [B, sum_k D_k]. MSSPlace's
// modality fusion (image, semantic, cloud, text) and the `*_concat` camera
// ablations. No parameters.
#include <vector>

#include "mssplace/autograd/context.hpp"
#include "mssplace/ops/shape.hpp"

namespace mssplace {

template <class T = float>
struct Concat {
  using scalar_type = T;
  using output_type = Var<T>;
  struct Options {};
  Concat() = default;
  explicit Concat(Rng&, Options = {}) {}

  /// xs: n >= 1 tensors [B, D_k] -> [B, sum D_k].
  output_type forward(Context<T>&, const std::vector<Var<T>>& xs) {
    MSSPLACE_CHECK(!xs.empty(), ShapeError, "Concat fusion: no inputs");
    for (std::size_t k = 0; k < xs.size(); ++k)
      MSSPLACE_CHECK(xs[k].shape().rank() == 2 && xs[k].dim(0) == xs[0].dim(0), ShapeError, "Concat fusion: input ",
                     k, " has shape ", xs[k].shape().str(), ", expected [", xs[0].dim(0), ", D]");
    if (xs.size() == 1) return xs[0];
    return ops::concat(xs, 1);
  }
  static constexpr int out_dim(int d, int n) { return d * n; }
};

}  // namespace mssplace
