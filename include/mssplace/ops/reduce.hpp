#pragma once
// Reductions over one dimension (keepdim = false, like torch.sum(x, dim) and
// torch.mean(x, dim)): [.., n, ..] -> [..] without that dimension. Full
// reductions to a scalar are sum_all / mean_all in elementwise.hpp.
#include "mssplace/autograd/context.hpp"
#include "mssplace/core/dispatch.hpp"
#include "mssplace/core/parallel.hpp"
#include "mssplace/ops/shape.hpp"

namespace mssplace::ops {

namespace detail {
// out[o, i] = scale * sum_k x[o, k, i].
template <class T>
Tensor<T> reduce_dim(const char* op, const Var<T>& x, int dim, bool mean, AxisSplit& ax, int& d) {
  const Shape& s = x.shape();
  d = wrap_dim(op, dim, s.rank());
  ax = AxisSplit(s, d);
  MSSPLACE_CHECK(!mean || ax.n > 0, ShapeError, op, ": dim ", d, " of ", s.str(), " is empty");
  Tensor<T> out(drop_dim(s, d));
  const T* xp = x.value().data();
  T* op_ = out.data();
  const index_t n = ax.n, inner = ax.inner;
  const T scale = mean ? T(1) / T(n) : T(1);
  // dispatched: the inner loops vectorise at the path's width (a plain build, sum over dim 1 of
  // [32, 256, 256] float: forward 1.2-1.5x faster on the avx2 and avx512 paths, backward 1.1-1.4x
  // on avx512, no steady gain on avx2)
  parallel_for_isa(0, ax.outer, [&](index_t o) {
    T* dst = op_ + o * inner;
    for (index_t k = 0; k < n; ++k) {
      const T* src = xp + (o * n + k) * inner;
      for (index_t i = 0; i < inner; ++i) dst[i] += src[i];
    }
    for (index_t i = 0; i < inner; ++i) dst[i] *= scale;
  }, ax.outer * n * inner >= (1 << 15) ? 2 : ax.outer + 1);
  return out;
}
// dx[o, k, i] += scale * g[o, i].
template <class T>
void reduce_dim_backward(Tensor<T>& gx, const Tensor<T>& g, const AxisSplit& ax, T scale) {
  const index_t n = ax.n, inner = ax.inner;
  T* dp = gx.data();
  const T* gp = g.data();
  parallel_for_isa(0, ax.outer, [&](index_t o) {
    for (index_t k = 0; k < n; ++k) {
      T* dst = dp + (o * n + k) * inner;
      const T* src = gp + o * inner;
      for (index_t i = 0; i < inner; ++i) dst[i] += scale * src[i];
    }
  }, ax.outer * n * inner >= (1 << 15) ? 2 : ax.outer + 1);
}
}  // namespace detail

/// Sum over dim. Backward: every element of the reduced lane gets the lane's gradient, dx[o, k, i] += g[o, i].
template <class T>
Var<T> sum(const Var<T>& x, int dim) {
  detail::AxisSplit ax;
  int d = 0;
  Tensor<T> out = detail::reduce_dim("sum", x, dim, false, ax, d);
  return x.context().record("sum_dim", std::move(out), {x}, [x, ax](Context<T>& c, const Tensor<T>& g) {
    if (auto* gx = c.grad_sink(x)) detail::reduce_dim_backward(*gx, g, ax, T(1));
  });
}

/// Mean over dim. Backward: dx[o, k, i] += g[o, i] / n.
template <class T>
Var<T> mean(const Var<T>& x, int dim) {
  detail::AxisSplit ax;
  int d = 0;
  Tensor<T> out = detail::reduce_dim("mean", x, dim, true, ax, d);
  return x.context().record("mean_dim", std::move(out), {x}, [x, ax](Context<T>& c, const Tensor<T>& g) {
    if (auto* gx = c.grad_sink(x)) detail::reduce_dim_backward(*gx, g, ax, T(1) / T(ax.n));
  });
}

}  // namespace mssplace::ops
