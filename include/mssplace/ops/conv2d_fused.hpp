#pragma once
// Inference-only conv2d -> eval BatchNorm -> (+ residual) -> (ReLU), the ResNet
// BasicBlock pattern, in one conv2d and at most one extra pass:
//   bn(conv(x, w))[o] = (conv(x, w)[o] - mean[o]) * s[o] + beta[o],  s = gamma / sqrt(var + eps)
//                     = conv(x, w[o] * s[o]) + (beta[o] - mean[o] * s[o])
// so BatchNorm folds into the weights and a bias (exact up to rounding), and
// the residual add and ReLU share one pass over the output instead of three.
// No tape: it throws when the context would need a gradient (use the unfused
// layers in training).
#include <cmath>
#include <type_traits>

#include "mssplace/core/dispatch.hpp"
#include "mssplace/ops/conv2d.hpp"

namespace mssplace::ops {

struct FoldedBatchNorm {
  double eps = 1e-5;
};

/// relu?(bn_eval(conv2d(x, w)) + residual?) with bn given by gamma, beta, running mean / var [Cout].
template <class T>
Var<T> conv2d_bn_eval(Context<T>& ctx, const Var<T>& x, const Tensor<T>& w, const Tensor<T>& gamma,
                      const Tensor<T>& beta, const Tensor<T>& mean, const Tensor<T>& var,
                      const std::type_identity_t<Var<T>>* residual,
                      bool relu, Conv2dOptions o = {}, FoldedBatchNorm bn = {}) {
  MSSPLACE_CHECK(!ctx.grad_enabled() || (!x.requires_grad() && (!residual || !residual->requires_grad())),
                 Error, "conv2d_bn_eval: inference only (no gradient); use conv2d + batch_norm when training");
  check_rank("conv2d_bn_eval", "weight", w.shape(), 4);
  const index_t Cout = w.dim(0), per = w.numel() / std::max<index_t>(1, Cout);
  for (const Tensor<T>* t : {&gamma, &beta, &mean, &var})
    check_shape("conv2d_bn_eval", "batch-norm vector", t->shape(), Shape{Cout});
  Tensor<T> wf = Tensor<T>::empty(w.shape()), bf = Tensor<T>::empty(Shape{Cout});
  for (index_t c = 0; c < Cout; ++c) {
    const T s = T(double(gamma[c]) / std::sqrt(double(var[c]) + bn.eps));
    bf[c] = beta[c] - mean[c] * s;
    for (index_t i = 0; i < per; ++i) wf[c * per + i] = w[c * per + i] * s;
  }
  const Var<T> wv = ctx.input(std::move(wf)), bv = ctx.input(std::move(bf));
  Var<T> y = conv2d(x, wv, &bv, o);
  if (!residual && !relu) return y;
  Tensor<T> yv = y.value();  // shares storage: y is off the tape, nothing else reads it yet
  if (residual) check_shape("conv2d_bn_eval", "residual", residual->shape(), y.shape());
  const T* r = residual ? residual->value().data() : nullptr;
  T* p = yv.data();
  const index_t n = yv.numel(), chunk = 1 << 14;
  parallel_for_isa(0, (n + chunk - 1) / chunk, [&](index_t b) {
    const index_t lo = b * chunk, hi = std::min(n, lo + chunk);
    if (r && relu)
      for (index_t i = lo; i < hi; ++i) p[i] = std::max(T(0), p[i] + r[i]);
    else if (r)
      for (index_t i = lo; i < hi; ++i) p[i] += r[i];
    else
      for (index_t i = lo; i < hi; ++i) p[i] = std::max(T(0), p[i]);
  });
  return y;
}

}  // namespace mssplace::ops
