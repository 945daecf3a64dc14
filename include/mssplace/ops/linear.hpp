#pragma once
// matmul and linear (fully connected). Every product is one row-major GEMM
// through kernels/gemm.hpp (OpenBLAS when built with it, else Eigen), on the one
// OpenMP pool; the backward GEMMs accumulate (beta = 1) into the gradients.
#include "mssplace/autograd/context.hpp"
#include "mssplace/kernels/gemm.hpp"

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
  const index_t M = a.dim(0), K = a.dim(1), N = b.dim(1);
  Tensor<T> out = Tensor<T>::empty(Shape{M, N});
  Tensor<T> av = a.value(), bv = b.value();
  kernels::gemm<T>(false, false, M, N, K, T(1), av.data(), K, bv.data(), N, T(0), out.data(), N);
  return ctx.record("matmul", std::move(out), {a, b}, [a, b, av, bv, M, K, N](Context<T>& c, const Tensor<T>& g) {
    if (auto* ga = c.grad_sink(a)) kernels::gemm<T>(false, true, M, K, N, T(1), g.data(), N, bv.data(), N, T(1), ga->data(), K);
    if (auto* gb = c.grad_sink(b)) kernels::gemm<T>(true, false, K, N, M, T(1), av.data(), K, g.data(), N, T(1), gb->data(), N);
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
  const index_t N = x.dim(0), I = x.dim(1), O = w.dim(0);
  Tensor<T> out = Tensor<T>::empty(Shape{N, O});
  Tensor<T> xv = x.value(), wv = w.value();
  kernels::gemm<T>(false, true, N, O, I, T(1), xv.data(), I, wv.data(), I, T(0), out.data(), O);
  if (b) out.matrix().rowwise() += b->value().row_vector();
  auto backward = [x, w, xv, wv, N, I, O](Context<T>& c, const Tensor<T>& g) {
    if (auto* gx = c.grad_sink(x)) kernels::gemm<T>(false, false, N, I, O, T(1), g.data(), O, wv.data(), I, T(1), gx->data(), I);
    if (auto* gw = c.grad_sink(w)) kernels::gemm<T>(true, false, O, I, N, T(1), g.data(), O, xv.data(), I, T(1), gw->data(), I);
  };
  if (!b) return ctx.record("linear", std::move(out), {x, w}, backward);
  Var<T> bias = *b;
  return ctx.record("linear", std::move(out), {x, w, bias}, [backward, bias](Context<T>& c, const Tensor<T>& g) {
    backward(c, g);
    if (auto* gb = c.grad_sink(bias)) gb->row_vector() += g.matrix().colwise().sum();
  });
}

}  // namespace mssplace::ops
