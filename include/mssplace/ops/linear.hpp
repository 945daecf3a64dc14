#pragma once
// matmul and linear (fully connected). GEMMs run through Eigen on row-major
// maps; Eigen parallelises them with the OpenMP pool.
#include "mssplace/autograd/context.hpp"

namespace mssplace::ops {

/// a [M, K] x b [K, N] -> [M, N].
/// Backward: da += g b^T, db += a^T g.
template <class T>
Var<T> matmul(const Var<T>& a, const Var<T>& b) {
  check_rank("matmul", "a", a.shape(), 2);
  check_rank("matmul", "b", b.shape(), 2);
  MSSPLACE_CHECK(a.dim(1) == b.dim(0), ShapeError, "matmul: a is ", a.shape().str(), " and b is ", b.shape().str(),
                 "; a's columns must equal b's rows");
  auto& ctx = a.context();
  Tensor<T> out = Tensor<T>::empty(Shape{a.dim(0), b.dim(1)});
  out.matrix().noalias() = a.value().matrix() * b.value().matrix();
  Tensor<T> av = a.value(), bv = b.value();
  return ctx.record("matmul", std::move(out), {a, b}, [a, b, av, bv](Context<T>& c, const Tensor<T>& g) {
    if (auto* ga = c.grad_sink(a)) ga->matrix().noalias() += g.matrix() * bv.matrix().transpose();
    if (auto* gb = c.grad_sink(b)) gb->matrix().noalias() += av.matrix().transpose() * g.matrix();
  });
}

/// x [N, in] W^T + b with W [out, in] (PyTorch nn.Linear layout), b [out] or undefined.
/// Backward: dx += g W, dW += g^T x, db += column sums of g.
template <class T>
Var<T> linear(const Var<T>& x, const Var<T>& w, const Var<T>* b = nullptr) {
  check_rank("linear", "input", x.shape(), 2);
  check_rank("linear", "weight", w.shape(), 2);
  MSSPLACE_CHECK(x.dim(1) == w.dim(1), ShapeError, "linear: input ", x.shape().str(), " has ", x.dim(1),
                 " features but weight ", w.shape().str(), " expects ", w.dim(1));
  if (b) check_shape("linear", "bias", b->shape(), Shape{w.dim(0)});
  auto& ctx = x.context();
  Tensor<T> out = Tensor<T>::empty(Shape{x.dim(0), w.dim(0)});
  out.matrix().noalias() = x.value().matrix() * w.value().matrix().transpose();
  if (b) out.matrix().rowwise() += b->value().row_vector();
  Tensor<T> xv = x.value(), wv = w.value();
  auto backward = [x, w, xv, wv](Context<T>& c, const Tensor<T>& g) {
    if (auto* gx = c.grad_sink(x)) gx->matrix().noalias() += g.matrix() * wv.matrix();
    if (auto* gw = c.grad_sink(w)) gw->matrix().noalias() += g.matrix().transpose() * xv.matrix();
  };
  if (!b) return ctx.record("linear", std::move(out), {x, w}, backward);
  Var<T> bias = *b;
  return ctx.record("linear", std::move(out), {x, w, bias}, [backward, bias](Context<T>& c, const Tensor<T>& g) {
    backward(c, g);
    if (auto* gb = c.grad_sink(bias)) gb->row_vector() += g.matrix().colwise().sum();
  });
}

}  // namespace mssplace::ops
