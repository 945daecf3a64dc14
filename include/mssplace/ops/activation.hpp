#pragma once
// Pointwise activations: relu, gelu (exact erf form, as torch.nn.GELU() with
// approximate='none'), sigmoid. Any shape; output has the input's shape.
// Large tensors are split into chunks run on the OpenMP pool.
#include <algorithm>
#include <cmath>
#include <unsupported/Eigen/SpecialFunctions>  // vectorised erf (Eigen's float erf is a rational approximation)

#include "mssplace/autograd/context.hpp"
#include "mssplace/core/parallel.hpp"

namespace mssplace::ops {

namespace detail {
/// Runs f(lo, hi) over [0, n) in chunks of 16K elements, in parallel when there are several.
template <class F>
void pointwise_chunks(index_t n, F&& f) {
  constexpr index_t chunk = 1 << 14;
  parallel_for(0, (n + chunk - 1) / chunk, [&](index_t c) { f(c * chunk, std::min(n, (c + 1) * chunk)); });
}
template <class T>
using ConstChunk = Eigen::Map<const Eigen::Array<T, Eigen::Dynamic, 1>>;  // unaligned slice [lo, hi)
template <class T>
using Chunk = Eigen::Map<Eigen::Array<T, Eigen::Dynamic, 1>>;
}  // namespace detail

/// max(x, 0).
/// Backward: dy/dx = 1 where x > 0, else 0 (PyTorch's choice at x = 0), so dx += g * [x > 0].
template <class T>
Var<T> relu(const Var<T>& x) {
  auto& ctx = x.context();
  const Tensor<T> xv = x.value();
  Tensor<T> out = Tensor<T>::empty(xv.shape());
  const T* xp = xv.data();
  T* op = out.data();
  detail::pointwise_chunks(xv.numel(), [&](index_t lo, index_t hi) {
    for (index_t i = lo; i < hi; ++i) op[i] = xp[i] > T(0) ? xp[i] : T(0);
  });
  return ctx.record("relu", std::move(out), {x}, [x, xv](Context<T>& c, const Tensor<T>& g) {
    if (auto* gx = c.grad_sink(x)) {
      const T* xp = xv.data();
      const T* gp = g.data();
      T* dp = gx->data();
      detail::pointwise_chunks(xv.numel(), [&](index_t lo, index_t hi) {
        for (index_t i = lo; i < hi; ++i)
          if (xp[i] > T(0)) dp[i] += gp[i];
      });
    }
  });
}

/// 0.5 x (1 + erf(x / sqrt 2)) = x Phi(x), Phi the standard normal CDF.
/// Backward: dy/dx = Phi(x) + x phi(x), phi(x) = exp(-x^2/2) / sqrt(2 pi), so dx += g (Phi(x) + x phi(x)).
template <class T>
Var<T> gelu(const Var<T>& x) {
  auto& ctx = x.context();
  const Tensor<T> xv = x.value();
  Tensor<T> out = Tensor<T>::empty(xv.shape());
  const T* xp = xv.data();
  T* op = out.data();
  const T inv_sqrt2 = T(0.70710678118654752440);
  detail::pointwise_chunks(xv.numel(), [&](index_t lo, index_t hi) {
    const detail::ConstChunk<T> xa(xp + lo, hi - lo);
    detail::Chunk<T>(op + lo, hi - lo) = T(0.5) * xa * (T(1) + (xa * inv_sqrt2).erf());
  });
  return ctx.record("gelu", std::move(out), {x}, [x, xv, inv_sqrt2](Context<T>& c, const Tensor<T>& g) {
    if (auto* gx = c.grad_sink(x)) {
      const T inv_sqrt_2pi = T(0.39894228040143267794);
      const T* xp = xv.data();
      const T* gp = g.data();
      T* dp = gx->data();
      detail::pointwise_chunks(xv.numel(), [&](index_t lo, index_t hi) {
        const detail::ConstChunk<T> xa(xp + lo, hi - lo), ga(gp + lo, hi - lo);
        detail::Chunk<T>(dp + lo, hi - lo) +=
            ga * (T(0.5) * (T(1) + (xa * inv_sqrt2).erf()) + inv_sqrt_2pi * xa * (T(-0.5) * xa.square()).exp());
      });
    }
  });
}

/// 1 / (1 + exp(-x)), finite for all x.
/// Backward: dy/dx = y (1 - y), so dx += g y (1 - y) using the cached output y.
template <class T>
Var<T> sigmoid(const Var<T>& x) {
  auto& ctx = x.context();
  const Tensor<T> xv = x.value();
  Tensor<T> out = Tensor<T>::empty(xv.shape());
  const T* xp = xv.data();
  T* op = out.data();
  detail::pointwise_chunks(xv.numel(), [&](index_t lo, index_t hi) {
    // exp(-x) overflows to inf for very negative x, giving exactly 0: no NaN.
    detail::Chunk<T>(op + lo, hi - lo) = (T(1) + (-detail::ConstChunk<T>(xp + lo, hi - lo)).exp()).inverse();
  });
  const Tensor<T> yv = out;  // shallow: the output is never modified after recording
  return ctx.record("sigmoid", std::move(out), {x}, [x, yv](Context<T>& c, const Tensor<T>& g) {
    if (auto* gx = c.grad_sink(x)) {
      const T* yp = yv.data();
      const T* gp = g.data();
      T* dp = gx->data();
      detail::pointwise_chunks(yv.numel(), [&](index_t lo, index_t hi) {
        for (index_t i = lo; i < hi; ++i) dp[i] += gp[i] * yp[i] * (T(1) - yp[i]);
      });
    }
  });
}

}  // namespace mssplace::ops
