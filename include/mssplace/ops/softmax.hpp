#pragma once
// softmax over one dimension of a tensor of any rank (torch.softmax(x, dim)),
// numerically stable: exp(x - max) / sum exp(x - max) along the dim.
// Used by the single-head self-attention fusion (softmax(Q K^T / sqrt d), dim -1).
#include <algorithm>
#include <cmath>

#include "mssplace/autograd/context.hpp"
#include "mssplace/core/dispatch.hpp"
#include "mssplace/core/parallel.hpp"
#include "mssplace/ops/shape.hpp"

namespace mssplace::ops {

/// softmax of x along dim (negative counts from the end).
/// Backward: for one lane y = softmax(x), dy_k/dx_j = y_k (delta_kj - y_j), so
/// dx_j = sum_k g_k y_k (delta_kj - y_j) = y_j (g_j - sum_k g_k y_k).
template <class T>
Var<T> softmax(const Var<T>& x, int dim = -1) {
  const Shape& s = x.shape();
  const int d = detail::wrap_dim("softmax", dim, s.rank());
  const detail::AxisSplit ax(s, d);
  MSSPLACE_CHECK(ax.n > 0, ShapeError, "softmax: dim ", d, " of ", s.str(), " is empty");
  Tensor<T> out = Tensor<T>::empty(s);
  const T* xp = x.value().data();
  T* yp = out.data();
  const index_t outer = ax.outer, n = ax.n, inner = ax.inner;
  const index_t min_par = outer * n * inner >= (1 << 14) ? 2 : outer + 1;
  using CA = Eigen::Map<const Eigen::Array<T, Eigen::Dynamic, 1>>;  // unaligned slices
  using A = Eigen::Map<Eigen::Array<T, Eigen::Dynamic, 1>>;
  // Block o is [n, inner]: row k = the inner-vector (o, k, :). Rows are processed as vectors,
  // so inner = 1 (the softmax over a contiguous last dim) and inner > 1 share one code path.
  // Dispatched (core/dispatch.hpp): compiled for the path, a plain build's forward measured 1.3-1.45x
  // faster on [32, 256, 256] float (avx2, avx512 paths); the backward gained nothing.
  parallel_for_isa(0, outer, [&](index_t o) {
    const T* xb = xp + o * n * inner;
    T* yb = yp + o * n * inner;
    if (inner == 1) {
      const CA xa(xb, n);
      A ya(yb, n);
      ya = (xa - xa.maxCoeff()).exp();
      ya *= T(1) / ya.sum();
      return;
    }
    Eigen::Array<T, Eigen::Dynamic, 1> m = CA(xb, inner), z = Eigen::Array<T, Eigen::Dynamic, 1>::Zero(inner);
    for (index_t k = 1; k < n; ++k) m = m.max(CA(xb + k * inner, inner));
    for (index_t k = 0; k < n; ++k) {
      A yk(yb + k * inner, inner);
      yk = (CA(xb + k * inner, inner) - m).exp();
      z += yk;
    }
    z = z.inverse();
    for (index_t k = 0; k < n; ++k) A(yb + k * inner, inner) *= z;
  }, min_par);
  const Tensor<T> yv = out;  // shallow: outputs are not modified after recording
  auto& ctx = x.context();
  return ctx.record("softmax", std::move(out), {x}, [x, yv, outer, n, inner, min_par](Context<T>& c,
                                                                                     const Tensor<T>& g) {
    if (auto* gx = c.grad_sink(x)) {
      const T* yp = yv.data();
      const T* gp = g.data();
      T* dp = gx->data();
      parallel_for(0, outer, [&](index_t o) {
        const index_t base = o * n * inner;
        if (inner == 1) {
          const CA ya(yp + base, n), ga(gp + base, n);
          const T dot = (ga * ya).sum();
          A(dp + base, n) += ya * (ga - dot);
          return;
        }
        Eigen::Array<T, Eigen::Dynamic, 1> dot = Eigen::Array<T, Eigen::Dynamic, 1>::Zero(inner);
        for (index_t k = 0; k < n; ++k) dot += CA(gp + base + k * inner, inner) * CA(yp + base + k * inner, inner);
        for (index_t k = 0; k < n; ++k) {
          const index_t e = base + k * inner;
          A(dp + e, inner) += CA(yp + e, inner) * (CA(gp + e, inner) - dot);
        }
      }, min_par);
    }
  });
}

}  // namespace mssplace::ops
