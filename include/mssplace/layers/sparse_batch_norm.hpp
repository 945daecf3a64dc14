#pragma once
// SparseBatchNorm<C>: MinkowskiBatchNorm, a BatchNorm1d over the feature rows
// of all voxels of the batch. State-dict names follow ME's wrapper module:
// "bn.weight", "bn.bias", "bn.running_mean", "bn.running_var" (γ = 1, β = 0,
// running mean 0, running variance 1 at construction).
#include <string_view>

#include "mssplace/sparse/batch_norm.hpp"

namespace mssplace {

template <int C, class T = float>
struct SparseBatchNorm {
  using scalar_type = T;
  using input_type = sparse::SparseTensor<3, T>;
  using output_type = sparse::SparseTensor<3, T>;
  static constexpr int in_channels = C, out_channels = C;
  using Options = sparse::BatchNormOptions;

  explicit SparseBatchNorm(Rng&, Options o = {})
      : opt(o), weight(Shape{C}), bias(Shape{C}), running_mean(Param<T>::buffer(Shape{C})),
        running_var(Param<T>::buffer(Shape{C})) {
    weight.value.fill(T(1));
    running_var.value.fill(T(1));
  }

  template <int D>
  sparse::SparseTensor<D, T> forward(Context<T>& ctx, const sparse::SparseTensor<D, T>& x) {
    MSSPLACE_CHECK(x.channels() == C, ShapeError, "SparseBatchNorm: input has ", x.channels(), " channels, expected ", C);
    return sparse::batch_norm(x, ctx.param(weight), ctx.param(bias), running_mean.value, running_var.value, opt);
  }
  template <class V>
  void visit_parameters(V& v) {
    v(std::string_view("bn.weight"), weight);
    v(std::string_view("bn.bias"), bias);
    v(std::string_view("bn.running_mean"), running_mean);
    v(std::string_view("bn.running_var"), running_var);
  }

  Options opt;
  Param<T> weight, bias, running_mean, running_var;
};

}  // namespace mssplace
