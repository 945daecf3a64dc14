#pragma once
// Add<T>: elementwise sum of the per-camera (or per-modality) descriptors, each
// [B, D] -> [B, D] (OPR src/opr/modules/fusion.py `Add`; MSSPlace's camera fusion:
// a SUM, not a mean). One input is returned as is. No parameters.
// A fusion takes `const std::vector<Var<T>>&` (the Fusion concept of compose/parallel.hpp).
#include <vector>

#include "mssplace/autograd/context.hpp"
#include "mssplace/ops/elementwise.hpp"

namespace mssplace {

template <class T = float>
struct Add {
  using scalar_type = T;
  using output_type = Var<T>;
  struct Options {};
  Add() = default;
  explicit Add(Rng&, Options = {}) {}

  /// xs: n >= 1 tensors of one shape -> their sum.
  output_type forward(Context<T>&, const std::vector<Var<T>>& xs) {
    MSSPLACE_CHECK(!xs.empty(), ShapeError, "Add fusion: no inputs");
    if (xs.size() == 1) return xs[0];
    return ops::sum(xs);
  }
  /// Output width for inputs of width d (n of them).
  static constexpr int out_dim(int d, int /*n*/) { return d; }
};

}  // namespace mssplace
