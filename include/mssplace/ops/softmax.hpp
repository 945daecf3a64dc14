#pragma once
// softmax over one dimension of a tensor of any rank (torch.softmax(x, dim)),
// numerically stable: exp(x - max) / sum exp(x - max) along the dim.
// Used by the single-head self-attention fusion (softmax(Q K^T / sqrt d), dim -1).
#include <algorithm>
#include <cmath>

#include "mssplace/autograd/context.hpp"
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
  const index_t n = ax.n, inner = ax.inner;
  // One lane = the n elements (o, :, i), stride inner.
  parallel_for(0, ax.outer * inner, [&](index_t lane) {
    const index_t base = (lane / inner) * n * inner + lane % inner;
    T m = xp[base];
    for (index_t k = 1; k < n; ++k) m = std::max(m, xp[base + k * inner]);
    T z = 0;
    for (index_t k = 0; k < n; ++k) {
      const T e = std::exp(xp[base + k * inner] - m);
      yp[base + k * inner] = e;
      z += e;
    }
    const T inv = T(1) / z;
    for (index_t k = 0; k < n; ++k) yp[base + k * inner] *= inv;
  }, ax.outer * inner * n >= (1 << 14) ? 2 : ax.outer * inner + 1);
  const Tensor<T> yv = out;  // shallow: outputs are not modified after recording
  auto& ctx = x.context();
  return ctx.record("softmax", std::move(out), {x}, [x, yv, n, inner, outer = ax.outer](Context<T>& c,
                                                                                          const Tensor<T>& g) {
    if (auto* gx = c.grad_sink(x)) {
      const T* yp = yv.data();
      const T* gp = g.data();
      T* dp = gx->data();
      parallel_for(0, outer * inner, [&](index_t lane) {
        const index_t base = (lane / inner) * n * inner + lane % inner;
        T dot = 0;
        for (index_t k = 0; k < n; ++k) dot += gp[base + k * inner] * yp[base + k * inner];
        for (index_t k = 0; k < n; ++k) {
          const index_t e = base + k * inner;
          dp[e] += yp[e] * (gp[e] - dot);
        }
      }, outer * inner * n >= (1 << 14) ? 2 : outer * inner + 1);
    }
  });
}

}  // namespace mssplace::ops
