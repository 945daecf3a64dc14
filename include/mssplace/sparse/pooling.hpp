#pragma once
// Per-sample ops on sparse tensors (rows may come in any order, samples
// interleaved; outputs are [B, C] ordered by batch index 0..B-1):
//   global_avg_pool  mean of the rows of each sample (ME MinkowskiGlobalAvgPooling)
//   broadcast_mul    row r of sample b times vector b (ME MinkowskiBroadcastMultiplication)
//   gem              (mean_v max(f_v, eps)^p)^(1/p) per sample, learnable p [1] (OPR MinkGeM)
#include <cmath>
#include <vector>

#include "mssplace/core/dispatch.hpp"
#include "mssplace/core/parallel.hpp"
#include "mssplace/ops/gem.hpp"
#include "mssplace/sparse/sparse_tensor.hpp"

namespace mssplace::sparse {

namespace detail {
/// Batch index of every row and the row count of every sample (all > 0, checked).
template <int D>
std::vector<index_t> sample_counts(const char* op, const CoordinateMap<D>& m, int B) {
  auto n = m.batch_counts(B);
  for (int b = 0; b < B; ++b)
    MSSPLACE_CHECK(n[static_cast<std::size_t>(b)] > 0, ValueError, op, ": sample ", b, " has no voxels");
  return n;
}
/// out[b] += rows of sample b (f(r, b) gives the row pointer to add), per sample in row order.
template <int D, class T, class F>
void per_sample_sum(const CoordinateMap<D>& m, index_t C, int B, F&& row_of, std::vector<double>& acc) {
  acc.assign(static_cast<std::size_t>(B * C), 0.0);
  for (index_t r = 0; r < m.size(); ++r) {
    const T* row = row_of(r);
    double* a = acc.data() + index_t(m.batch_of(r)) * C;
    for (index_t j = 0; j < C; ++j) a[j] += row[j];
  }
}
}  // namespace detail

/// s_b = mean of the rows of sample b, [B, C]. Backward: dx_r += g_{b(r)} / n_{b(r)}.
template <int D, class T>
Var<T> global_avg_pool(const SparseTensor<D, T>& x) {
  const auto mp = x.manager->map_ptr(x.stride);
  const int B = x.batch_size();
  const index_t C = x.channels();
  const auto n = detail::sample_counts("sparse::global_avg_pool", *mp, B);
  const T* X = x.feats.value().data();
  std::vector<double> acc;
  detail::per_sample_sum<D, T>(*mp, C, B, [&](index_t r) { return X + r * C; }, acc);
  Tensor<T> out = Tensor<T>::empty(Shape{B, C});
  for (int b = 0; b < B; ++b)
    for (index_t j = 0; j < C; ++j) out[b * C + j] = T(acc[static_cast<std::size_t>(b * C + j)] / double(n[static_cast<std::size_t>(b)]));
  Var<T> f = x.feats;
  return x.context().record("sparse_global_avg_pool", std::move(out), {f}, [f, mp, n, C](Context<T>& c, const Tensor<T>& g) {
    if (auto* gx = c.grad_sink(f)) {
      T* DX = gx->data();
      parallel_for_isa(0, mp->size(), [&](index_t r) {
        const index_t b = mp->batch_of(r);
        const T inv = T(1.0 / double(n[static_cast<std::size_t>(b)]));
        for (index_t j = 0; j < C; ++j) DX[r * C + j] += g[b * C + j] * inv;
      }, 4096);
    }
  });
}

/// y_r = x_r * s_{b(r)} (channel-wise), s [B, C]. Backward: dx_r += g_r s_b, ds_b += sum_{r in b} g_r x_r.
template <int D, class T>
SparseTensor<D, T> broadcast_mul(const SparseTensor<D, T>& x, const Var<T>& s) {
  const int B = x.batch_size();
  const index_t C = x.channels();
  check_shape("sparse::broadcast_mul", "per-sample vector", s.shape(), Shape{B, C});
  const auto mp = x.manager->map_ptr(x.stride);
  const Tensor<T> xv = x.feats.value(), sv = s.value();
  Tensor<T> out = Tensor<T>::empty(xv.shape());
  const T *X = xv.data(), *S = sv.data();
  T* Y = out.data();
  parallel_for_isa(0, mp->size(), [&](index_t r) {
    const T* sb = S + index_t(mp->batch_of(r)) * C;
    for (index_t j = 0; j < C; ++j) Y[r * C + j] = X[r * C + j] * sb[j];
  }, 4096);
  Var<T> f = x.feats;
  Var<T> y = x.context().record("sparse_broadcast_mul", std::move(out), {f, s},
                                [f, s, xv, sv, mp, B, C](Context<T>& c, const Tensor<T>& g) {
    const T *X = xv.data(), *S = sv.data(), *G = g.data();
    if (auto* gx = c.grad_sink(f)) {
      T* DX = gx->data();
      parallel_for_isa(0, mp->size(), [&](index_t r) {
        const T* sb = S + index_t(mp->batch_of(r)) * C;
        for (index_t j = 0; j < C; ++j) DX[r * C + j] += G[r * C + j] * sb[j];
      }, 4096);
    }
    if (auto* gs = c.grad_sink(s)) {
      std::vector<double> acc(static_cast<std::size_t>(B * C), 0.0);
      for (index_t r = 0; r < mp->size(); ++r) {
        double* a = acc.data() + index_t(mp->batch_of(r)) * C;
        for (index_t j = 0; j < C; ++j) a[j] += double(G[r * C + j]) * X[r * C + j];
      }
      for (index_t i = 0; i < B * C; ++i) (*gs)[i] += T(acc[static_cast<std::size_t>(i)]);
    }
  });
  return x.with_feats(y);
}

/// GeM per sample: c = max(f, eps), y = c^p, m_b = mean_{v in b} y_v, g_b = m_b^(1/p), [B, C].
/// Backward: the dense GeM's derivation (ops::gem_dx_scale / gem_dp, ops/gem.hpp) over the
/// n_b voxels of each sample, in double; c_v^(p-1) is evaluated as y_v / f_v (f_v >= eps).
template <int D, class T>
Var<T> gem(const SparseTensor<D, T>& x, const Var<T>& p, double eps = 1e-6) {
  check_shape("sparse::gem", "p", p.shape(), Shape{1});
  const auto mp = x.manager->map_ptr(x.stride);
  const int B = x.batch_size();
  const index_t C = x.channels(), N = x.size();
  const auto n = detail::sample_counts("sparse::gem", *mp, B);
  const T pv = p.value()[0];
  const Tensor<T> xv = x.feats.value();
  // y = exp(p ln c), vectorised over chunks of rows; ln c is kept for the backward.
  Tensor<T> lnc = Tensor<T>::empty(xv.shape()), y = Tensor<T>::empty(xv.shape());
  parallel_chunks_isa(N * C, [&](int, std::int64_t lo, std::int64_t hi) {
    const index_t len = hi - lo;
    Eigen::Map<const Eigen::Array<T, Eigen::Dynamic, 1>> xa(xv.data() + lo, len);
    Eigen::Map<Eigen::Array<T, Eigen::Dynamic, 1>> la(lnc.data() + lo, len), ya(y.data() + lo, len);
    la = xa.max(T(eps)).log();
    ya = (la * pv).exp();
  }, 1 << 15);
  std::vector<double> m;
  const T* Yp = y.data();
  detail::per_sample_sum<D, T>(*mp, C, B, [&](index_t r) { return Yp + r * C; }, m);
  for (int b = 0; b < B; ++b)
    for (index_t j = 0; j < C; ++j) m[static_cast<std::size_t>(b * C + j)] /= double(n[static_cast<std::size_t>(b)]);
  Tensor<T> out = Tensor<T>::empty(Shape{B, C});
  for (index_t i = 0; i < B * C; ++i) out[i] = T(std::pow(m[static_cast<std::size_t>(i)], 1.0 / double(pv)));
  Var<T> f = x.feats;
  Tensor<T> gv = out;
  return x.context().record("sparse_gem", std::move(out), {f, p},
                            [f, p, xv, lnc, y, m, n, gv, pv, eps, mp, B, C](Context<T>& c, const Tensor<T>& g) {
    const T *X = xv.data(), *Y = y.data(), *L = lnc.data(), *G = g.data();
    // coef_b,j = G g / (m n_b): dx_v = coef * y_v / c_v.
    std::vector<double> coef(static_cast<std::size_t>(B * C));
    for (int b = 0; b < B; ++b)
      for (index_t j = 0; j < C; ++j) {
        const auto i = static_cast<std::size_t>(b * C + j);
        coef[i] = ops::gem_dx_scale(double(G[i]), double(gv[static_cast<index_t>(i)]), m[i],
                                            double(n[static_cast<std::size_t>(b)]));
      }
    if (auto* gx = c.grad_sink(f)) {
      T* DX = gx->data();
      parallel_for_isa(0, mp->size(), [&](index_t r) {
        const double* cb = coef.data() + index_t(mp->batch_of(r)) * C;
        for (index_t j = 0; j < C; ++j) {
          const index_t i = r * C + j;
          if (X[i] >= T(eps)) DX[i] += T(cb[j] * double(Y[i]) / double(X[i]));
        }
      }, 2048);
    }
    if (auto* gp = c.grad_sink(p)) {
      std::vector<double> yl(static_cast<std::size_t>(B * C), 0.0);  // sum_v y ln c per sample
      for (index_t r = 0; r < mp->size(); ++r) {
        double* a = yl.data() + index_t(mp->batch_of(r)) * C;
        for (index_t j = 0; j < C; ++j) a[j] += double(Y[r * C + j]) * L[r * C + j];
      }
      double dp = 0;
      const double P = pv;
      for (int b = 0; b < B; ++b)
        for (index_t j = 0; j < C; ++j) {
          const auto i = static_cast<std::size_t>(b * C + j);
          dp += ops::gem_dp(double(G[i]), double(gv[static_cast<index_t>(i)]), m[i],
                                    yl[i] / double(n[static_cast<std::size_t>(b)]), P);
        }
      (*gp)[0] += T(dp);
    }
  });
}

}  // namespace mssplace::sparse
