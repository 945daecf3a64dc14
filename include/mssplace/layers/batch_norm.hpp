#pragma once
// BatchNorm2d<C, T> ([N, C, H, W]) and BatchNorm1d<C, T> ([N, C]): PyTorch
// nn.BatchNorm*d with affine and running statistics. Parameters "weight" (1)
// and "bias" (0), buffers "running_mean" (0), "running_var" (1) and
// "num_batches_tracked" (a count, stored as T; int64 in PyTorch). Train mode
// (ctx.training()) normalises with batch statistics and updates the buffers;
// eval uses the buffers.
#include <string_view>

#include "mssplace/autograd/context.hpp"
#include "mssplace/ops/batch_norm.hpp"

namespace mssplace {

namespace detail {
template <int C, int Rank, class T>
struct BatchNormNd {
  static_assert(C > 0, "BatchNorm<C>: channel count must be positive");
  using scalar_type = T;
  using input_type = Var<T>;
  using output_type = Var<T>;
  static constexpr int in_channels = C;
  static constexpr int out_channels = C;

  struct Options {
    double momentum = 0.1;  ///< running = (1 - momentum) running + momentum batch
    double eps = 1e-5;
  };

  explicit BatchNormNd(Rng&, Options o = {})
      : opt(o),
        weight(Shape{C}),
        bias(Shape{C}),
        running_mean(Param<T>::buffer(Shape{C})),
        running_var(Param<T>::buffer(Shape{C})),
        num_batches_tracked(Param<T>::buffer(Shape{})) {
    weight.value.fill(T(1));
    running_var.value.fill(T(1));
  }

  output_type forward(Context<T>& ctx, const input_type& x) {
    return ops::batch_norm(x, ctx.param(weight), ctx.param(bias), running_mean.value, running_var.value,
                           begin_call(ctx, x));
  }

  /// relu(forward(x) + residual) (residual optional) as one fused op (ops::batch_norm_relu):
  /// what ResNet blocks and Sequential's BatchNorm-ReLU pairs run when training; the same
  /// values as the three ops up to rounding.
  output_type forward_relu(Context<T>& ctx, const input_type& x, const Var<T>* residual = nullptr) {
    return ops::batch_norm_relu(x, ctx.param(weight), ctx.param(bias), running_mean.value, running_var.value,
                                begin_call(ctx, x), residual);
  }

  template <class V>
  void visit_parameters(V& v) {
    v(std::string_view("weight"), weight);
    v(std::string_view("bias"), bias);
    v(std::string_view("running_mean"), running_mean);
    v(std::string_view("running_var"), running_var);
    v(std::string_view("num_batches_tracked"), num_batches_tracked);
  }

  Options opt;
  Param<T> weight, bias;
  Param<T> running_mean, running_var, num_batches_tracked;  ///< buffers (not trainable)

 private:
  /// What both forwards do first: the rank check and, in training, PyTorch's batch count.
  ops::BatchNormOptions begin_call(Context<T>& ctx, const input_type& x) {
    MSSPLACE_CHECK(x.shape().rank() == Rank, ShapeError, Rank == 4 ? "BatchNorm2d" : "BatchNorm1d", ": input has shape ",
                   x.shape().str(), ", expected rank ", Rank);
    if (ctx.training()) num_batches_tracked.value[0] += T(1);
    return {.momentum = opt.momentum, .eps = opt.eps};
  }
};

}  // namespace detail

/// Batch norm over [N, C, H, W] (statistics over N, H, W per channel).
template <int C, class T = float>
struct BatchNorm2d : detail::BatchNormNd<C, 4, T> {
  using detail::BatchNormNd<C, 4, T>::BatchNormNd;
};
/// Batch norm over [N, C] (statistics over N per channel).
template <int C, class T = float>
struct BatchNorm1d : detail::BatchNormNd<C, 2, T> {
  using detail::BatchNormNd<C, 2, T>::BatchNormNd;
};

}  // namespace mssplace
