#pragma once
// Pointwise activations: relu, gelu (exact erf form, as torch.nn.GELU() with
// approximate='none'), sigmoid. Any shape; output has the input's shape.
// Large tensors are split into chunks run on the OpenMP pool.
#include <algorithm>
#include <cmath>
#include <unsupported/Eigen/SpecialFunctions>  // vectorised erf (Eigen's float erf is a rational approximation)

#include "mssplace/autograd/context.hpp"
#include "mssplace/core/dispatch.hpp"
#include "mssplace/core/parallel.hpp"

namespace mssplace::ops {

namespace detail {
/// Runs f(lo, hi) over [0, n) in chunks of 16K elements, in parallel when there are several.
template <class F>
void pointwise_chunks(index_t n, F&& f) {
  constexpr index_t chunk = 1 << 14;
  parallel_for_isa(0, (n + chunk - 1) / chunk, [&](index_t c) { f(c * chunk, std::min(n, (c + 1) * chunk)); });
}
template <class T>
using ConstChunk = Eigen::Map<const Eigen::Array<T, Eigen::Dynamic, 1>>;  // unaligned slice [lo, hi)
template <class T>
using Chunk = Eigen::Map<Eigen::Array<T, Eigen::Dynamic, 1>>;

/// The scaffold every pointwise op shares: y = f(x) chunk by chunk on the
/// pool, and a backward that adds g * f'(.) chunk by chunk.
///   fwd(x, y, n): y[0, n) = f(x[0, n))
///   bwd(s, g, dx, n): dx[0, n) += g * f' where s is the saved tensor's chunk:
///   the input, or the output when `save_output` (f' is cheaper from y).
template <class T, class Fwd, class Bwd>
Var<T> pointwise(const char* name, const Var<T>& x, bool save_output, Fwd fwd, Bwd bwd) {
  auto& ctx = x.context();
  const Tensor<T> xv = x.value();
  Tensor<T> out = Tensor<T>::empty(xv.shape());
  const T* xp = xv.data();
  T* op = out.data();
  pointwise_chunks(xv.numel(), [&](index_t lo, index_t hi) { fwd(xp + lo, op + lo, hi - lo); });
  const Tensor<T> saved = save_output ? out : xv;  // shallow: never modified after recording
  return ctx.record(name, std::move(out), {x}, [x, saved, bwd](Context<T>& c, const Tensor<T>& g) {
    if (auto gx = c.grad_slot(x)) {
      const T* sp = saved.data();
      const T* gp = g.data();
      T* dp = gx->data();
      const bool fresh = gx.fresh;  // first term: zero each chunk just before adding (in cache)
      pointwise_chunks(saved.numel(), [&](index_t lo, index_t hi) {
        if (fresh) std::fill(dp + lo, dp + hi, T(0));
        bwd(sp + lo, gp + lo, dp + lo, hi - lo);
      });
    }
  });
}
}  // namespace detail

/// max(x, 0).
/// Backward: dy/dx = 1 where x > 0, else 0 (PyTorch's choice at x = 0), so dx += g * [x > 0].
template <class T>
Var<T> relu(const Var<T>& x) {
  return detail::pointwise<T>(
      "relu", x, false,
      [](const T* xp, T* yp, index_t n) {
        for (index_t i = 0; i < n; ++i) yp[i] = xp[i] > T(0) ? xp[i] : T(0);
      },
      [](const T* xp, const T* gp, T* dp, index_t n) {
        for (index_t i = 0; i < n; ++i)
          if (xp[i] > T(0)) dp[i] += gp[i];
      });
}

/// 0.5 x (1 + erf(x / sqrt 2)) = x Phi(x), Phi the standard normal CDF.
/// Backward: dy/dx = Phi(x) + x phi(x), phi(x) = exp(-x^2/2) / sqrt(2 pi), so dx += g (Phi(x) + x phi(x)).
template <class T>
Var<T> gelu(const Var<T>& x) {
  static constexpr T inv_sqrt2 = T(0.70710678118654752440), inv_sqrt_2pi = T(0.39894228040143267794);
  return detail::pointwise<T>(
      "gelu", x, false,
      [](const T* xp, T* yp, index_t n) {
        const detail::ConstChunk<T> xa(xp, n);
        detail::Chunk<T>(yp, n) = T(0.5) * xa * (T(1) + (xa * inv_sqrt2).erf());
      },
      [](const T* xp, const T* gp, T* dp, index_t n) {
        const detail::ConstChunk<T> xa(xp, n), ga(gp, n);
        detail::Chunk<T>(dp, n) +=
            ga * (T(0.5) * (T(1) + (xa * inv_sqrt2).erf()) + inv_sqrt_2pi * xa * (T(-0.5) * xa.square()).exp());
      });
}

/// 1 / (1 + exp(-x)), finite for all x.
/// Backward: dy/dx = y (1 - y), so dx += g y (1 - y) using the saved output y.
template <class T>
Var<T> sigmoid(const Var<T>& x) {
  return detail::pointwise<T>(
      "sigmoid", x, true,
      [](const T* xp, T* yp, index_t n) {
        // exp(-x) overflows to inf for very negative x, giving exactly 0: no NaN.
        detail::Chunk<T>(yp, n) = (T(1) + (-detail::ConstChunk<T>(xp, n)).exp()).inverse();
      },
      [](const T* yp, const T* gp, T* dp, index_t n) {
        for (index_t i = 0; i < n; ++i) dp[i] += gp[i] * yp[i] * (T(1) - yp[i]);
      });
}

}  // namespace mssplace::ops
