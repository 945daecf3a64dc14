#pragma once
// Generalized-mean (GeM) pooling, Radenovic et al., "Fine-tuning CNN image
// retrieval with no human annotation" (TPAMI 2018), as in OPR's GeM module:
//   y = ( mean_i max(x_i, eps)^p )^(1/p),  p a learnable scalar (Var of shape [1]).
// gem:   [N, C, H, W] -> [N, C] (mean over H x W; batch dim kept even for N = 1).
// gem1d: [B, D, n]    -> [B, D] (mean over the last axis; GeMFusion over cameras).
// One fused node; the composed clamp -> pow -> mean -> pow is the test oracle.
#include <cmath>
#include <vector>

#include "mssplace/autograd/context.hpp"
#include "mssplace/core/dispatch.hpp"
#include "mssplace/core/parallel.hpp"

namespace mssplace::ops {

// The one GeM derivation, shared by the dense kernels below and sparse::gem
// (sparse/pooling.hpp). Over a set of m values x_i (a row here, a sample's
// voxels there): s = (1/m) sum_i xc_i^p with xc = max(x, eps); y = s^(1/p).
//   dy/dx_i = (1/p) s^(1/p-1) (1/m) p xc_i^(p-1) [x_i >= eps] = y / (m s) xc_i^(p-1) [x_i >= eps]
//     (s^(1/p-1) = y/s; PyTorch's clamp(min) passes the gradient where x >= eps);
//   y = exp(log(s)/p)  =>  dy/dp = y (-log(s)/p^2 + (1/p) (ds/dp)/s),  ds/dp = (1/m) sum_i xc_i^p log xc_i.
// A is the arithmetic type (T for the dense kernels, double for the sparse sums).
/// g dy/dx_i / xc_i^(p-1) (zero where x_i < eps): the upstream gradient g times y / (m s).
template <class A>
A gem_dx_scale(A g, A y, A s, A m) {
  return g * y / (m * s);
}
/// g dy/dp, with ds_dp = (1/m) sum_i xc_i^p log xc_i.
template <class A>
A gem_dp(A g, A y, A s, A ds_dp, A p) {
  return g * y * (-std::log(s) / (p * p) + ds_dp / (p * s));
}

namespace detail {
template <class T>
using ConstRowArray = Eigen::Map<const Eigen::Array<T, Eigen::Dynamic, 1>>;  // unaligned row view
template <class T>
using RowArray = Eigen::Map<Eigen::Array<T, Eigen::Dynamic, 1>>;

/// GeM over rows of a [rows, m] tensor; out has rows elements (shape out_shape).
// Forward per row r: s_r = (1/m) sum_i xc_i^p, y_r = s_r^(1/p); backward by gem_dx_scale / gem_dp
// (x^p evaluated as exp(p log xc), recomputed instead of cached); dp += sum_r g_r dy_r/dp.
template <class T>
Var<T> gem_rows(const char* op, const Var<T>& x, const Var<T>& p, double eps, index_t rows, index_t m,
                const Shape& out_shape) {
  check_shape(op, "p", p.shape(), Shape{1});
  MSSPLACE_CHECK(m > 0, ShapeError, op, ": input ", x.shape().str(), " has nothing to pool over");
  const T pv = p.value()[0];
  MSSPLACE_CHECK(std::isfinite(double(pv)) && pv != T(0), ValueError, op, ": p must be finite and non-zero, got ",
                 pv);
  MSSPLACE_CHECK(eps > 0, ValueError, op, ": eps must be positive, got ", eps);
  const T e = T(eps);
  const Tensor<T> xv = x.value();
  Tensor<T> out = Tensor<T>::empty(out_shape);
  Tensor<T> sv = Tensor<T>::empty(Shape{rows});  // s_r, kept for backward
  const T* xp = xv.data();
  T* yp = out.data();
  T* sp = sv.data();
  const index_t min_par = rows * m >= (1 << 14) ? 2 : rows + 1;
  parallel_for_isa(0, rows, [&](index_t r) {
    const ConstRowArray<T> xr(xp + r * m, m);
    const T s = (pv * xr.max(e).log()).exp().sum() / T(m);
    sp[r] = s;
    yp[r] = std::exp(std::log(s) / pv);
  }, min_par);
  const Tensor<T> yv = out;  // shallow: outputs are not modified after recording
  auto& ctx = x.context();
  return ctx.record(op, std::move(out), {x, p}, [x, p, xv, yv, sv, pv, e, rows, m, min_par](Context<T>& c,
                                                                                            const Tensor<T>& g) {
    Tensor<T>* gx = c.grad_sink(x);
    Tensor<T>* gp = c.grad_sink(p);
    std::vector<T> dp_rows(gp ? static_cast<std::size_t>(rows) : 0);
    const T* xp = xv.data();
    parallel_for_isa(0, rows, [&](index_t r) {
      const T s = sv[r], y = yv[r], gr = g[r];
      const ConstRowArray<T> xr(xp + r * m, m);
      const Eigen::Array<T, Eigen::Dynamic, 1> lx = xr.max(e).log();
      if (gx) {
        const T coef = gem_dx_scale(gr, y, s, T(m));
        RowArray<T> dr(gx->data() + r * m, m);
        dr += coef * ((pv - T(1)) * lx).exp() * (xr >= e).template cast<T>();
      }
      if (gp) {
        const T ds = ((pv * lx).exp() * lx).sum() / T(m);
        dp_rows[static_cast<std::size_t>(r)] = gem_dp(gr, y, s, ds, pv);
      }
    }, min_par);
    if (gp) {
      T acc = 0;
      for (T v : dp_rows) acc += v;  // fixed order: deterministic
      (*gp)[0] += acc;
    }
  });
}
}  // namespace detail

/// Spatial GeM: x [N, C, H, W], p [1] -> [N, C]. eps is the clamp floor (OPR: 1e-6).
template <class T>
Var<T> gem(const Var<T>& x, const Var<T>& p, double eps = 1e-6) {
  check_rank("gem", "x", x.shape(), 4);
  const Shape& s = x.shape();
  return detail::gem_rows("gem", x, p, eps, s[0] * s[1], s[2] * s[3], Shape{s[0], s[1]});
}

/// GeM over the last axis: x [B, D, n], p [1] -> [B, D] (OPR GeMFusion over n stacked descriptors).
template <class T>
Var<T> gem1d(const Var<T>& x, const Var<T>& p, double eps = 1e-6) {
  check_rank("gem1d", "x", x.shape(), 3);
  const Shape& s = x.shape();
  return detail::gem_rows("gem1d", x, p, eps, s[0] * s[1], s[2], Shape{s[0], s[1]});
}

}  // namespace mssplace::ops
