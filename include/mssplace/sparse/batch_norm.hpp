#pragma once
// Sparse batch norm: BatchNorm1d on the feature matrix [N, C], statistics over
// all active voxels of the whole batch (MinkowskiBatchNorm, reference §5.2,
// §12.7). Train: biased batch variance to normalise, unbiased variance into the
// running estimate, r <- (1 - momentum) r + momentum * batch. Eval: running stats.
// Sums are accumulated in double, one partial per thread, combined in thread order.
#include <cmath>
#include <vector>

#include "mssplace/core/parallel.hpp"
#include "mssplace/sparse/sparse_tensor.hpp"

namespace mssplace::sparse {

struct BatchNormOptions {
  double momentum = 0.1;
  double eps = 1e-5;
};

namespace detail {
/// Per-column sums of f(row pointer, column) over rows, in double.
template <class T, class F>
void column_sums(index_t n, index_t c, F&& f, std::vector<double>& s1, std::vector<double>& s2) {
  const int nt = std::max(1, num_threads());
  std::vector<std::vector<double>> p1(static_cast<std::size_t>(nt)), p2(static_cast<std::size_t>(nt));
  const int used = parallel_chunks(n, [&](int t, std::int64_t lo, std::int64_t hi) {
    auto& a = p1[static_cast<std::size_t>(t)];
    auto& b = p2[static_cast<std::size_t>(t)];
    a.assign(static_cast<std::size_t>(c), 0.0);
    b.assign(static_cast<std::size_t>(c), 0.0);
    for (std::int64_t r = lo; r < hi; ++r) f(r, a.data(), b.data());
  }, 2048);
  s1.assign(static_cast<std::size_t>(c), 0.0);
  s2.assign(static_cast<std::size_t>(c), 0.0);
  for (int t = 0; t < used; ++t)
    for (index_t j = 0; j < c; ++j) {
      s1[static_cast<std::size_t>(j)] += p1[static_cast<std::size_t>(t)][static_cast<std::size_t>(j)];
      s2[static_cast<std::size_t>(j)] += p2[static_cast<std::size_t>(t)][static_cast<std::size_t>(j)];
    }
}
}  // namespace detail

/// Batch norm of the features x [N, C] with affine weight/bias [C]; train mode from the context.
/// Backward (train): with xhat = (x - mean) * istd, dbeta = sum g, dgamma = sum g xhat,
///   dx = gamma istd (g - dbeta/N - xhat dgamma/N).  Eval: dx = g gamma / sqrt(running_var + eps).
template <class T>
Var<T> batch_norm_rows(const Var<T>& x, const Var<T>& weight, const Var<T>& bias, Tensor<T>& running_mean,
                       Tensor<T>& running_var, BatchNormOptions o = {}) {
  check_rank("sparse::batch_norm", "features", x.shape(), 2);
  const index_t n = x.dim(0), C = x.dim(1);
  check_shape("sparse::batch_norm", "weight", weight.shape(), Shape{C});
  check_shape("sparse::batch_norm", "bias", bias.shape(), Shape{C});
  check_shape("sparse::batch_norm", "running_mean", running_mean.shape(), Shape{C});
  check_shape("sparse::batch_norm", "running_var", running_var.shape(), Shape{C});
  auto& ctx = x.context();
  const bool train = ctx.training();
  MSSPLACE_CHECK(!train || n > 1, ValueError, "sparse::batch_norm: training needs more than one voxel (got ", n,
                 ")");
  const Tensor<T> xv = x.value();
  const T* X = xv.data();
  std::vector<double> mean(static_cast<std::size_t>(C)), istd(static_cast<std::size_t>(C));
  if (train) {
    std::vector<double> s1, s2;
    detail::column_sums<T>(n, C, [&](index_t r, double* a, double* b) {
      const T* row = X + r * C;
      for (index_t j = 0; j < C; ++j) {
        a[j] += row[j];
        b[j] += double(row[j]) * row[j];
      }
    }, s1, s2);
    for (index_t j = 0; j < C; ++j) {
      const auto u = static_cast<std::size_t>(j);
      mean[u] = s1[u] / double(n);
      const double var = std::max(0.0, s2[u] / double(n) - mean[u] * mean[u]);
      istd[u] = 1.0 / std::sqrt(var + o.eps);
      running_mean[j] = T((1 - o.momentum) * running_mean[j] + o.momentum * mean[u]);
      running_var[j] = T((1 - o.momentum) * running_var[j] + o.momentum * var * double(n) / double(n - 1));
    }
  } else {
    for (index_t j = 0; j < C; ++j) {
      mean[static_cast<std::size_t>(j)] = running_mean[j];
      istd[static_cast<std::size_t>(j)] = 1.0 / std::sqrt(double(running_var[j]) + o.eps);
    }
  }
  Tensor<T> a = Tensor<T>::empty(Shape{C}), b = Tensor<T>::empty(Shape{C});
  for (index_t j = 0; j < C; ++j) {
    const auto u = static_cast<std::size_t>(j);
    a[j] = T(double(weight.value()[j]) * istd[u]);
    b[j] = T(double(bias.value()[j]) - mean[u] * double(weight.value()[j]) * istd[u]);
  }
  Tensor<T> out = Tensor<T>::empty(xv.shape());
  T* Y = out.data();
  parallel_chunks(n, [&](int, std::int64_t lo, std::int64_t hi) {
    for (std::int64_t r = lo; r < hi; ++r)
      for (index_t j = 0; j < C; ++j) Y[r * C + j] = X[r * C + j] * a[j] + b[j];
  }, 2048);
  return ctx.record("sparse_batch_norm", std::move(out), {x, weight, bias},
                    [x, weight, bias, xv, a, mean, istd, train, n, C](Context<T>& c, const Tensor<T>& g) {
    const T* X = xv.data();
    const T* G = g.data();
    std::vector<double> sg, sgx;  // sum g, sum g x per channel
    detail::column_sums<T>(n, C, [&](index_t r, double* p, double* q) {
      for (index_t j = 0; j < C; ++j) {
        p[j] += G[r * C + j];
        q[j] += double(G[r * C + j]) * X[r * C + j];
      }
    }, sg, sgx);
    std::vector<double> dgamma(static_cast<std::size_t>(C));
    for (index_t j = 0; j < C; ++j) {
      const auto u = static_cast<std::size_t>(j);
      dgamma[u] = istd[u] * (sgx[u] - mean[u] * sg[u]);  // sum g * xhat
    }
    if (auto* gw = c.grad_sink(weight))
      for (index_t j = 0; j < C; ++j) (*gw)[j] += T(dgamma[static_cast<std::size_t>(j)]);
    if (auto* gb = c.grad_sink(bias))
      for (index_t j = 0; j < C; ++j) (*gb)[j] += T(sg[static_cast<std::size_t>(j)]);
    if (auto* gx = c.grad_sink(x)) {
      T* DX = gx->data();
      if (!train) {
        parallel_chunks(n, [&](int, std::int64_t lo, std::int64_t hi) {
          for (std::int64_t r = lo; r < hi; ++r)
            for (index_t j = 0; j < C; ++j) DX[r * C + j] += G[r * C + j] * a[j];
        }, 2048);
        return;
      }
      // dx = a (g - sg/N - xhat dgamma/N), xhat = (x - mean) istd  ->  dx = a g + k1 x + k0.
      Tensor<T> k1 = Tensor<T>::empty(Shape{C}), k0 = Tensor<T>::empty(Shape{C});
      for (index_t j = 0; j < C; ++j) {
        const auto u = static_cast<std::size_t>(j);
        const double s = double(a[j]) * dgamma[u] * istd[u] / double(n);
        k1[j] = T(-s);
        k0[j] = T(-double(a[j]) * sg[u] / double(n) + s * mean[u]);
      }
      parallel_chunks(n, [&](int, std::int64_t lo, std::int64_t hi) {
        for (std::int64_t r = lo; r < hi; ++r)
          for (index_t j = 0; j < C; ++j) DX[r * C + j] += G[r * C + j] * a[j] + X[r * C + j] * k1[j] + k0[j];
      }, 2048);
    }
  });
}

/// Sparse batch norm: batch_norm_rows on x's features, same map.
template <int D, class T>
SparseTensor<D, T> batch_norm(const SparseTensor<D, T>& x, const Var<T>& weight, const Var<T>& bias,
                              Tensor<T>& running_mean, Tensor<T>& running_var, BatchNormOptions o = {}) {
  return x.with_feats(batch_norm_rows(x.feats, weight, bias, running_mean, running_var, o));
}

}  // namespace mssplace::sparse
