#pragma once
// L2 normalisation along one dimension (torch.nn.functional.normalize(x, p=2, dim, eps)):
//   y = x / max(||x||_2, eps)   per lane (the vector of x along dim)
// Used by NetVLAD (input, intra- and final normalisation; layers/netvlad.hpp).
#include <algorithm>
#include <cmath>

#include "mssplace/autograd/context.hpp"
#include "mssplace/core/dispatch.hpp"
#include "mssplace/core/parallel.hpp"
#include "mssplace/ops/shape.hpp"

namespace mssplace::ops {

/// x / max(||x||, eps) along dim (negative counts from the end).
/// Backward, per lane with r = ||x||: where r > eps, y = x / r and dy/dx = (I - y y^T) / r, so
/// dx = (g - y (y . g)) / r; where r <= eps the denominator is the constant eps: dx = g / eps.
template <class T>
Var<T> l2_normalize(const Var<T>& x, int dim = 1, double eps = 1e-12) {
  const Shape& s = x.shape();
  const int d = detail::wrap_dim("l2_normalize", dim, s.rank());
  MSSPLACE_CHECK(eps > 0, ValueError, "l2_normalize: eps must be positive, got ", eps);
  const detail::AxisSplit ax(s, d);
  const index_t outer = ax.outer, n = ax.n, inner = ax.inner;
  Tensor<T> out = Tensor<T>::empty(s);
  // max(||x||, eps) per lane, negated where the norm was clamped to eps (the backward's branch)
  Tensor<T> denom = Tensor<T>::empty(Shape{outer * inner});
  const T* xp = x.value().data();
  T* yp = out.data();
  T* dp = denom.data();
  const index_t min_par = outer * n * inner >= (1 << 14) ? 2 : outer + 1;
  parallel_for_isa(0, outer, [&](index_t o) {
    for (index_t i = 0; i < inner; ++i) {
      const T* xl = xp + o * n * inner + i;
      double ss = 0;
      for (index_t k = 0; k < n; ++k) ss += double(xl[k * inner]) * double(xl[k * inner]);
      const double norm = std::sqrt(ss);
      const T r = static_cast<T>(std::max(norm, eps));
      dp[o * inner + i] = norm > eps ? r : -r;
      T* yl = yp + o * n * inner + i;
      for (index_t k = 0; k < n; ++k) yl[k * inner] = xl[k * inner] / r;
    }
  }, min_par);
  const Tensor<T> yv = out;  // shallow: outputs are not modified after recording
  auto& ctx = x.context();
  return ctx.record("l2_normalize", std::move(out), {x}, [x, yv, denom, outer, n, inner, min_par](
                                                             Context<T>& c, const Tensor<T>& g) {
    Tensor<T>* gx = c.grad_sink(x);
    if (!gx) return;
    const T* yp = yv.data();
    const T* gp = g.data();
    const T* rp = denom.data();
    T* op = gx->data();
    parallel_for_isa(0, outer, [&](index_t o) {
      for (index_t i = 0; i < inner; ++i) {
        const index_t base = o * n * inner + i;
        const T signed_r = rp[o * inner + i], r = std::abs(signed_r);
        double dot = 0;
        if (signed_r > 0)
          for (index_t k = 0; k < n; ++k) dot += double(yp[base + k * inner]) * double(gp[base + k * inner]);
        for (index_t k = 0; k < n; ++k)
          op[base + k * inner] += (gp[base + k * inner] - yp[base + k * inner] * static_cast<T>(dot)) / r;
      }
    }, min_par);
  });
}

}  // namespace mssplace::ops
