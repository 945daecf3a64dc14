#pragma once
// Shape ops: concat, stack, split, reshape, flatten, transpose (any two dims),
// rot90 (quarter turns of the last two dims).
// All take dims in PyTorch style (negative counts from the end) and copy data
// except reshape/flatten, which return views sharing the input's storage.
// Also home of detail::wrap_dim / detail::AxisSplit, used by softmax and reduce.
#include <algorithm>
#include <cstring>
#include <vector>

#include "mssplace/autograd/context.hpp"
#include "mssplace/core/dispatch.hpp"
#include "mssplace/core/parallel.hpp"

namespace mssplace::ops {

namespace detail {
/// Maps dim in [-rank, rank) to [0, rank) or throws ShapeError naming op.
inline int wrap_dim(const char* op, int dim, int rank) {
  MSSPLACE_CHECK(dim >= -rank && dim < rank, ShapeError, op, ": dim ", dim, " out of range for a rank-", rank,
                 " tensor (expected ", -rank, " <= dim < ", rank, ")");
  return dim < 0 ? dim + rank : dim;
}
/// A shape seen as [outer, n, inner] around dimension d (element (o, k, i) at (o n + k) inner + i).
struct AxisSplit {
  index_t outer = 1, n = 1, inner = 1;
  AxisSplit() = default;
  AxisSplit(const Shape& s, int d) {
    for (int i = 0; i < d; ++i) outer *= s[i];
    n = s[d];
    for (int i = d + 1; i < s.rank(); ++i) inner *= s[i];
  }
};
/// s without dimension d.
inline Shape drop_dim(const Shape& s, int d) {
  Shape r;
  for (int i = 0; i < s.rank(); ++i)
    if (i != d) r.push_back(s[i]);
  return r;
}
/// For o in [0, outer): dst[o * dst_stride + dst_off + i] (+)= src[o * src_stride + src_off + i],
/// i < block. The kernel of concat/stack/split forward (copy) and backward (accumulate).
template <class T>
void copy_blocks(const T* src, index_t src_stride, index_t src_off, T* dst, index_t dst_stride, index_t dst_off,
                 index_t block, index_t outer, bool accumulate) {
  if (block == 0) return;
  // dispatched: the accumulating copy vectorises at the path's width (a plain build's concat
  // backward on [32, 256, 256] float measured 1.45x faster on the avx512 path)
  parallel_for_isa(
      0, outer,
      [&](index_t o) {
        const T* sp = src + o * src_stride + src_off;
        T* dp = dst + o * dst_stride + dst_off;
        if (accumulate) {
          for (index_t i = 0; i < block; ++i) dp[i] += sp[i];
        } else {
          std::memcpy(dp, sp, static_cast<std::size_t>(block) * sizeof(T));
        }
      },
      outer * block >= (1 << 15) ? 2 : outer + 1);
}
}  // namespace detail

/// Concatenation along dim of a non-empty list; all other extents must agree.
/// Backward: input k owns the slice [off_k, off_k + n_k) of dim, so dx_k += g[..., slice, ...].
template <class T>
Var<T> concat(const std::vector<Var<T>>& xs, int dim) {
  MSSPLACE_CHECK(!xs.empty(), ShapeError, "concat: empty list");
  const Shape& s0 = xs[0].shape();
  const int d = detail::wrap_dim("concat", dim, s0.rank());
  index_t n_total = 0;
  for (std::size_t k = 0; k < xs.size(); ++k) {
    const Shape& s = xs[k].shape();
    bool ok = s.rank() == s0.rank();
    for (int i = 0; ok && i < s.rank(); ++i) ok = i == d || s[i] == s0[i];
    MSSPLACE_CHECK(ok, ShapeError, "concat: input ", k, " has shape ", s.str(), ", expected ", s0.str(),
                   " except in dim ", d);
    n_total += s[d];
  }
  Shape os = s0;
  os[d] = n_total;
  const detail::AxisSplit ax(os, d);
  Tensor<T> out = Tensor<T>::empty(os);
  index_t off = 0;
  std::vector<index_t> offs;
  for (const auto& x : xs) {
    const index_t block = x.dim(d) * ax.inner;
    offs.push_back(off);
    detail::copy_blocks(x.value().data(), block, 0, out.data(), n_total * ax.inner, off, block, ax.outer, false);
    off += block;
  }
  auto& ctx = xs[0].context();
  return ctx.record_n("concat", std::move(out), xs, [xs, offs, ax, d, n_total](Context<T>& c, const Tensor<T>& g) {
    for (std::size_t k = 0; k < xs.size(); ++k)
      if (auto* gx = c.grad_sink(xs[k]))
        detail::copy_blocks(g.data(), n_total * ax.inner, offs[k], gx->data(), xs[k].dim(d) * ax.inner, 0,
                            xs[k].dim(d) * ax.inner, ax.outer, true);
  });
}

/// Stacks a non-empty list of same-shape values along a new dim (-(rank+1) <= dim <= rank).
/// Backward: dx_k += g[..., k, ...] (the k-th slice of the new dim).
template <class T>
Var<T> stack(const std::vector<Var<T>>& xs, int dim) {
  MSSPLACE_CHECK(!xs.empty(), ShapeError, "stack: empty list");
  const Shape& s0 = xs[0].shape();
  const int d = detail::wrap_dim("stack", dim, s0.rank() + 1);
  for (std::size_t k = 0; k < xs.size(); ++k)
    MSSPLACE_CHECK(xs[k].shape() == s0, ShapeError, "stack: input ", k, " has shape ", xs[k].shape().str(),
                   ", expected ", s0.str());
  Shape os;
  for (int i = 0; i < d; ++i) os.push_back(s0[i]);
  os.push_back(static_cast<index_t>(xs.size()));
  for (int i = d; i < s0.rank(); ++i) os.push_back(s0[i]);
  const detail::AxisSplit ax(os, d);
  const index_t total = ax.n * ax.inner;
  Tensor<T> out = Tensor<T>::empty(os);
  for (std::size_t k = 0; k < xs.size(); ++k)
    detail::copy_blocks(xs[k].value().data(), ax.inner, 0, out.data(), total, static_cast<index_t>(k) * ax.inner,
                        ax.inner, ax.outer, false);
  auto& ctx = xs[0].context();
  return ctx.record_n("stack", std::move(out), xs, [xs, ax, total](Context<T>& c, const Tensor<T>& g) {
    for (std::size_t k = 0; k < xs.size(); ++k)
      if (auto* gx = c.grad_sink(xs[k]))
        detail::copy_blocks(g.data(), total, static_cast<index_t>(k) * ax.inner, gx->data(), ax.inner, 0, ax.inner,
                            ax.outer, true);
  });
}

/// Splits x along dim into pieces of the given sizes (they must sum to x's extent there).
/// Backward of piece k: dx[..., off_k + j, ...] += g_k[..., j, ...].
template <class T>
std::vector<Var<T>> split(const Var<T>& x, const std::vector<index_t>& sizes, int dim) {
  const Shape& s = x.shape();
  const int d = detail::wrap_dim("split", dim, s.rank());
  index_t sum = 0;
  for (index_t n : sizes) {
    MSSPLACE_CHECK(n >= 0, ShapeError, "split: negative size ", n);
    sum += n;
  }
  MSSPLACE_CHECK(sum == s[d], ShapeError, "split: sizes sum to ", sum, " but x ", s.str(), " has ", s[d],
                 " in dim ", d);
  const detail::AxisSplit ax(s, d);
  const index_t total = ax.n * ax.inner;
  auto& ctx = x.context();
  std::vector<Var<T>> outs;
  index_t off = 0;
  for (index_t n : sizes) {
    Shape os = s;
    os[d] = n;
    Tensor<T> out = Tensor<T>::empty(os);
    const index_t block = n * ax.inner;
    detail::copy_blocks(x.value().data(), total, off, out.data(), block, 0, block, ax.outer, false);
    outs.push_back(ctx.record("split", std::move(out), {x}, [x, total, off, block, ax](Context<T>& c, const Tensor<T>& g) {
      if (auto* gx = c.grad_sink(x)) detail::copy_blocks(g.data(), block, 0, gx->data(), total, off, block, ax.outer, true);
    }));
    off += block;
  }
  return outs;
}

/// A view of x with a new shape of the same element count (storage is shared).
/// Backward: dx += g seen in x's shape.
template <class T>
Var<T> reshape(const Var<T>& x, const Shape& shape) {
  MSSPLACE_CHECK(shape.numel() == x.value().numel(), ShapeError, "reshape: cannot view ", x.shape().str(), " (",
                 x.value().numel(), " elements) as ", shape.str(), " (", shape.numel(), " elements)");
  auto& ctx = x.context();
  return ctx.record("reshape", x.value().reshape(shape), {x}, [x](Context<T>& c, const Tensor<T>& g) {
    if (auto* gx = c.grad_sink(x)) gx->array() += g.array();
  });
}

/// Merges dims start_dim..end into one: [d0, .., d_{s-1}, prod(rest)] (a view, like reshape).
template <class T>
Var<T> flatten(const Var<T>& x, int start_dim = 1) {
  const Shape& s = x.shape();
  const int d = detail::wrap_dim("flatten", start_dim, std::max(1, s.rank()));
  Shape os;
  index_t rest = 1;
  for (int i = 0; i < s.rank(); ++i) {
    if (i < d)
      os.push_back(s[i]);
    else
      rest *= s[i];
  }
  os.push_back(rest);
  return reshape(x, os);
}

/// Swaps dims d0 and d1 (copying into a contiguous result).
/// Backward: transposition is its own inverse, so dx += transpose(g, d0, d1).
template <class T>
Var<T> transpose(const Var<T>& x, int d0, int d1) {
  const Shape& s = x.shape();
  int a = detail::wrap_dim("transpose", d0, s.rank());
  int b = detail::wrap_dim("transpose", d1, s.rank());
  if (a > b) std::swap(a, b);
  auto& ctx = x.context();
  if (a == b)  // identity (still a copy, like the a != b case)
    return ctx.record("transpose", x.value().clone(), {x}, [x](Context<T>& c, const Tensor<T>& g) {
      if (auto* gx = c.grad_sink(x)) gx->array() += g.array();
    });
  Shape os = s;
  std::swap(os[a], os[b]);
  // x seen as [A, n0, B, n1, C]; out as [A, n1, B, n0, C].
  index_t A = 1, B = 1, C = 1;
  for (int i = 0; i < a; ++i) A *= s[i];
  for (int i = a + 1; i < b; ++i) B *= s[i];
  for (int i = b + 1; i < s.rank(); ++i) C *= s[i];
  const index_t n0 = s[a], n1 = s[b];
  // accumulate = false: dst (out layout) = src (x layout); true: dst (x layout) += src (out layout).
  // C = 1 (swapping the last dim) moves single elements: 32 x 32 tiles keep both sides in cache.
  auto kernel = [A, B, C, n0, n1](const T* src, T* dst, bool accumulate) {
    constexpr index_t ts = 32;
    const index_t tiles = (n0 + ts - 1) / ts;
    const index_t min_par = A * n0 * B * n1 * C >= (1 << 15) ? 2 : A * B * tiles + 1;
    parallel_for_isa(0, A * B * tiles, [&](index_t job) {
      const index_t it = job % tiles, bb = (job / tiles) % B, aa = job / (tiles * B);
      const index_t i_hi = std::min(n0, (it + 1) * ts);
      const index_t xs = C, ys = B * n0 * C;  // steps of j in x and in out
      for (index_t jt = 0; jt < n1; jt += ts) {
        const index_t j_hi = std::min(n1, jt + ts);
        for (index_t i = it * ts; i < i_hi; ++i) {
          const index_t x0 = ((aa * n0 + i) * B + bb) * n1 * C;  // x[a, i, b, 0, :]
          const index_t y0 = ((aa * n1) * B + bb) * n0 * C + i * C;  // out[a, 0, b, i, :]
          if (C == 1) {
            if (!accumulate)
              for (index_t j = jt; j < j_hi; ++j) dst[y0 + j * ys] = src[x0 + j];
            else
              for (index_t j = jt; j < j_hi; ++j) dst[x0 + j] += src[y0 + j * ys];
          } else {
            for (index_t j = jt; j < j_hi; ++j) {
              const index_t xi = x0 + j * xs, yi = y0 + j * ys;
              if (!accumulate)
                std::memcpy(dst + yi, src + xi, static_cast<std::size_t>(C) * sizeof(T));
              else
                for (index_t c = 0; c < C; ++c) dst[xi + c] += src[yi + c];
            }
          }
        }
      }
    }, min_par);
  };
  Tensor<T> out = Tensor<T>::empty(os);
  kernel(x.value().data(), out.data(), false);
  return ctx.record("transpose", std::move(out), {x}, [x, kernel](Context<T>& c, const Tensor<T>& g) {
    if (auto* gx = c.grad_sink(x)) kernel(g.data(), gx->data(), true);
  });
}

namespace detail {
/// dst (planes x H' x W', the turned layout) = or += src (planes x H x W) turned by k quarter turns
/// counter-clockwise (torch.rot90(x, k, (-2, -1))): out[i, j] = x[j, W-1-i] (k = 1),
/// x[H-1-i, W-1-j] (k = 2), x[H-1-j, i] (k = 3).
template <class T>
void turn_planes(const T* src, T* dst, index_t planes, index_t H, index_t W, int k, bool accumulate) {
  const index_t Ho = (k % 2) ? W : H, Wo = (k % 2) ? H : W, n = H * W;
  parallel_for_isa(0, planes, [&](index_t p) {
    const T* x = src + p * n;
    T* y = dst + p * n;
    for (index_t i = 0; i < Ho; ++i)
      for (index_t j = 0; j < Wo; ++j) {
        const index_t at = k == 0 ? i * W + j : k == 1 ? j * W + (W - 1 - i) : k == 2 ? (H - 1 - i) * W + (W - 1 - j)
                                                                                      : (H - 1 - j) * W + i;
        if (accumulate)
          y[i * Wo + j] += x[at];
        else
          y[i * Wo + j] = x[at];
      }
  }, n * planes >= (1 << 15) ? 2 : planes + 1);
}
}  // namespace detail

/// Turns the last two dims (H, W) by k quarter turns counter-clockwise, as torch.rot90(x, k, (-2, -1));
/// any k (negative turns clockwise); odd k gives [..., W, H].
/// Backward: a turn is a permutation whose inverse is the turn by -k, so dx += rot90(g, -k).
template <class T>
Var<T> rot90(const Var<T>& x, int k) {
  const Shape& s = x.shape();
  MSSPLACE_CHECK(s.rank() >= 2, ShapeError, "rot90: input has shape ", s.str(), ", expected at least 2 dims");
  const int q = ((k % 4) + 4) % 4;
  const index_t H = s[s.rank() - 2], W = s[s.rank() - 1], planes = H * W > 0 ? s.numel() / (H * W) : 0;
  Shape os = s;
  if (q % 2) std::swap(os[os.rank() - 2], os[os.rank() - 1]);
  Tensor<T> out = Tensor<T>::empty(os);
  detail::turn_planes(x.value().data(), out.data(), planes, H, W, q, false);
  return x.context().record("rot90", std::move(out), {x}, [x, q, planes, H, W](Context<T>& c, const Tensor<T>& g) {
    // g is x turned by q: turning it by 4 - q (its own H, W swapped when q is odd) gives x's layout.
    if (auto* gx = c.grad_sink(x)) detail::turn_planes(g.data(), gx->data(), planes, q % 2 ? W : H, q % 2 ? H : W, (4 - q) % 4, true);
  });
}

}  // namespace mssplace::ops
