#pragma once
// Generalized sparse convolution (MinkowskiEngine 0.5.4 semantics, reference §6):
//   sparse::conv           stride 1 keeps the map; stride S outputs floor(c/(sS))*(sS) sites;
//   sparse::conv_transpose outputs the existing finer map (or generates one);
//   kernel 1, stride 1     is a plain matmul F W with W [Cin, Cout].
// Weights are [K^D, Cin, Cout] (x-fastest kernel index), [Cin, Cout] for K = 1.
//
// Kernel: gather - GEMM - scatter per kernel index. The identity index of a
// stride-1 map (the centre) is one GEMM on the whole feature matrix, without
// gathering, run first with every thread. The other indices run one after the
// other, each split into row blocks over the threads: within one index every
// output row occurs at most once, so the blocks scatter without conflicts or
// per-thread buffers, and every output row sums its terms in kernel-index order
// whatever the thread count. The weight gradient gives each index its own
// slice: indices are split into bins, one per thread (largest first onto the
// least-loaded bin, a fixed rule).
#include <algorithm>
#include <memory>
#include <numeric>
#include <vector>

#include "mssplace/core/dispatch.hpp"
#include "mssplace/core/parallel.hpp"
#include "mssplace/kernels/gemm.hpp"
#include "mssplace/sparse/sparse_tensor.hpp"

namespace mssplace::sparse {

struct ConvOptions {
  int kernel = 3;
  int stride = 1;
};

namespace detail {

/// Kernel indices other than the identity, per bin: largest pair count first, each onto the least-loaded bin.
inline std::vector<std::vector<int>> balance(const KernelMap& km, int bins) {
  std::vector<int> order;
  for (int k = 0; k < km.volume; ++k)
    if (km.pairs(k) > 0 && k != km.identity_k) order.push_back(k);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return km.pairs(a) > km.pairs(b); });
  std::vector<std::vector<int>> out(static_cast<std::size_t>(bins));
  std::vector<index_t> load(static_cast<std::size_t>(bins), 0);
  for (int k : order) {
    const auto b = static_cast<std::size_t>(std::min_element(load.begin(), load.end()) - load.begin());
    out[b].push_back(k);
    load[b] += km.pairs(k);
  }
  for (auto& v : out) std::sort(v.begin(), v.end());
  return out;
}

/// Bins for the weight gradient: one per thread unless the gathered work is small.
inline int conv_bins(const KernelMap& km, index_t cin, index_t cout) {
  const index_t gathered = km.total_pairs() - (km.identity_k >= 0 ? km.pairs(km.identity_k) : 0);
  const double work = double(gathered) * double(cin) * double(cout);
  if (work < 4e5 || in_parallel()) return 1;
  return std::max(1, std::min(num_threads(), km.volume));
}

/// A short row copy the compiler vectorises inline (memmove's call overhead dominates 64-float rows).
template <class T>
inline void copy_row(const T* __restrict src, T* __restrict dst, index_t n) {
  for (index_t j = 0; j < n; ++j) dst[j] = src[j];
}

/// Y[dst rows] += (X[src rows] W) for n pairs of one kernel index; scratch holds 2 gathered blocks.
template <class T>
void gemm_pairs(const T* X, index_t cx, const T* Wk, bool transpose_w, index_t cy, T* Y, const std::int32_t* src,
                const std::int32_t* dst, index_t n, std::vector<T>& scratch) {
  scratch.resize(static_cast<std::size_t>(n * (cx + cy)));
  T* g = scratch.data();
  T* p = g + n * cx;
  for (index_t i = 0; i < n; ++i) copy_row(X + index_t(src[i]) * cx, g + i * cx, cx);
  // P = G W_k (W_k stored [cx, cy]) or G W_k^T (W_k stored [cy, cx]).
  kernels::gemm<T>(false, transpose_w, n, cy, cx, T(1), g, cx, Wk, transpose_w ? cx : cy, T(0), p, cy);
  for (index_t i = 0; i < n; ++i) {
    T* y = Y + index_t(dst[i]) * cy;
    const T* q = p + i * cy;
    for (index_t j = 0; j < cy; ++j) y[j] += q[j];
  }
}

/// out[n_dst, cy] (+)= sum over k of the map's contributions, Y = X W_k (or X W_k^T with in/out
/// exchanged when backward = true). With overwrite, out's prior contents are ignored (the map
/// must have an identity index, whose GEMM then writes instead of adding).
template <class T>
void conv_accumulate(const KernelMap& km, const T* X, index_t cx, const T* W, bool backward, index_t cy, Tensor<T>& out,
                     bool overwrite = false) {
  MSSPLACE_CHECK(!overwrite || km.identity_k >= 0, Error, "sparse conv: overwrite needs an identity kernel index");
  T* Y = out.data();
  if (km.identity_k >= 0) {  // Y (+)= X W_k on the whole matrix (stride-1 centre), all threads in BLAS
    const T* Wk = W + index_t(km.identity_k) * cx * cy;
    kernels::gemm<T>(false, backward, out.dim(0), cy, cx, T(1), X, cx, Wk, backward ? cx : cy,
                         overwrite ? T(0) : T(1), Y, cy);
  }
  // Row blocks of at least ~64 KFLOP per thread, so that small indices stay on one thread.
  const std::int64_t min_rows = std::max<std::int64_t>(16, (std::int64_t{1} << 16) / std::max<index_t>(1, cx * cy));
  for (int k = 0; k < km.volume; ++k) {
    if (k == km.identity_k || km.pairs(k) == 0) continue;
    const T* Wk = W + index_t(k) * cx * cy;
    const std::int32_t* src = backward ? km.out(k) : km.in(k);
    const std::int32_t* dst = backward ? km.in(k) : km.out(k);
    parallel_chunks_isa(km.pairs(k), [&](int, std::int64_t lo, std::int64_t hi) {
      static thread_local std::vector<T> scratch;  // reused across calls: no page faults
      gemm_pairs(X, cx, Wk, backward, cy, Y, src + lo, dst + lo, hi - lo, scratch);
    }, min_rows);
  }
}

/// dW_k += X[in rows]^T G[out rows] for every k (each k owns its slice: no conflicts).
template <class T>
void conv_weight_grad(const KernelMap& km, const T* X, index_t cin, const T* G, index_t cout, T* dW) {
  if (km.identity_k >= 0)  // dW_k += X^T G, all threads in BLAS
    kernels::gemm<T>(true, false, cin, cout, km.n_in, T(1), X, cin, G, cout, T(1),
                         dW + index_t(km.identity_k) * cin * cout, cout);
  const int nb = conv_bins(km, cin, cout);
  const auto bins = balance(km, nb);
  parallel_chunks_isa(nb, [&](int, std::int64_t lo, std::int64_t hi) {
    static thread_local std::vector<T> scratch;  // reused across calls: no page faults
    for (std::int64_t b = lo; b < hi; ++b)
      for (int k : bins[static_cast<std::size_t>(b)]) {
        T* dWk = dW + index_t(k) * cin * cout;
        const index_t n = km.pairs(k);
        scratch.resize(static_cast<std::size_t>(n * (cin + cout)));
        T* xg = scratch.data();
        T* gg = xg + n * cin;
        const std::int32_t* in = km.in(k);
        const std::int32_t* out = km.out(k);
        for (index_t i = 0; i < n; ++i) {
          copy_row(X + index_t(in[i]) * cin, xg + i * cin, cin);
          copy_row(G + index_t(out[i]) * cout, gg + i * cout, cout);
        }
        kernels::gemm<T>(true, false, cin, cout, n, T(1), xg, cin, gg, cout, T(1), dWk, cout);
      }
  });
}

/// Features [n_out, Cout] = sum_k scatter(gather(x) W_k) over a kernel map.
/// Backward: dX[in] += dY[out] W_k^T, dW_k += X[in]^T dY[out] (same pairs, roles exchanged).
template <class T>
Var<T> kernel_conv(const char* op, const Var<T>& x, const Var<T>& w, std::shared_ptr<const KernelMap> km) {
  const index_t cin = x.dim(1), cout = w.dim(-1);
  const bool identity = km->identity_k >= 0;  // its GEMM writes every row: no zero fill needed
  Tensor<T> out = identity ? Tensor<T>::empty(Shape{km->n_out, cout}) : Tensor<T>(Shape{km->n_out, cout});
  const Tensor<T> xv = x.value(), wv = w.value();
  conv_accumulate(*km, xv.data(), cin, wv.data(), false, cout, out, identity);
  return x.context().record(op, std::move(out), {x, w}, [x, w, xv, wv, km, cin, cout](Context<T>& c, const Tensor<T>& g) {
    if (auto* gx = c.grad_sink(x)) conv_accumulate(*km, g.data(), cout, wv.data(), true, cin, *gx);
    if (auto* gw = c.grad_sink(w)) conv_weight_grad(*km, xv.data(), cin, g.data(), cout, gw->data());
  });
}

/// Kernel size 1, stride 1: Y = X W with W [Cin, Cout] on the feature matrix (one BLAS GEMM;
/// Eigen's product is several times slower on these tall matrices, above all X^T G).
/// Backward: dX += G W^T, dW += X^T G.
template <class T>
Var<T> pointwise_conv(const Var<T>& x, const Var<T>& w) {
  const index_t n = x.dim(0), cin = x.dim(1), cout = w.dim(1);
  const Tensor<T> xv = x.value(), wv = w.value();
  Tensor<T> out = Tensor<T>::empty(Shape{n, cout});
  kernels::gemm<T>(false, false, n, cout, cin, T(1), xv.data(), cin, wv.data(), cout, T(0), out.data(), cout);
  return x.context().record("sparse_conv_1x1", std::move(out), {x, w}, [x, w, xv, wv, n, cin, cout](Context<T>& c, const Tensor<T>& g) {
    if (auto* gx = c.grad_sink(x))
      kernels::gemm<T>(false, true, n, cin, cout, T(1), g.data(), cout, wv.data(), cout, T(1), gx->data(), cin);
    if (auto* gw = c.grad_sink(w))
      kernels::gemm<T>(true, false, cin, cout, n, T(1), xv.data(), cin, g.data(), cout, T(1), gw->data(), cout);
  });
}

template <int D, class T>
void check_weight(const char* op, const SparseTensor<D, T>& x, const Var<T>& w, int kernel) {
  MSSPLACE_CHECK(kernel >= 1, ValueError, op, ": kernel size ", kernel, " must be >= 1");
  const index_t V = kernel_volume(kernel, D);
  const bool ok = V == 1 ? (w.shape().rank() == 2 && w.dim(0) == x.channels())
                         : (w.shape().rank() == 3 && w.dim(0) == V && w.dim(1) == x.channels());
  if (ok) return;
  if (V == 1)
    fail<ShapeError>(op, ": kernel has shape ", w.shape().str(), ", expected [", x.channels(),
                     ", Cout] for kernel size 1 and ", x.channels(), " input channels");
  fail<ShapeError>(op, ": kernel has shape ", w.shape().str(), ", expected [", V, ", ", x.channels(),
                   ", Cout] for kernel size ", kernel, " and ", x.channels(), " input channels");
}

}  // namespace detail

/// Sparse convolution of x with kernel w (see the header comment for shapes and semantics).
template <int D, class T>
SparseTensor<D, T> conv(const SparseTensor<D, T>& x, const Var<T>& w, ConvOptions o = {}) {
  detail::check_weight("sparse::conv", x, w, o.kernel);
  MSSPLACE_CHECK(o.stride >= 1, ValueError, "sparse::conv: stride ", o.stride, " must be >= 1");
  if (o.kernel == 1 && o.stride == 1) return x.with_feats(detail::pointwise_conv(x.feats, w));
  const int out_stride = x.manager->strided(x.stride, o.stride);
  auto km = x.manager->kernel_map(x.stride, out_stride, KernelSpec{o.kernel, o.stride, false});
  return SparseTensor<D, T>{detail::kernel_conv("sparse_conv", x.feats, w, std::move(km)), x.manager, out_stride};
}

/// Transposed sparse convolution (default k2 s2): output stride x.stride / S on the existing
/// map at that stride; each fine site f gets W[idx((f - c)/(s/S))]^T x(c) from its parent c.
template <int D, class T>
SparseTensor<D, T> conv_transpose(const SparseTensor<D, T>& x, const Var<T>& w, ConvOptions o = {2, 2}) {
  detail::check_weight("sparse::conv_transpose", x, w, o.kernel);
  MSSPLACE_CHECK(o.stride >= 1, ValueError, "sparse::conv_transpose: stride ", o.stride, " must be >= 1");
  const int out_stride = x.manager->transposed(x.stride, o.kernel, o.stride);
  auto km = x.manager->kernel_map(x.stride, out_stride, KernelSpec{o.kernel, o.stride, true});
  return SparseTensor<D, T>{detail::kernel_conv("sparse_conv_transpose", x.feats, w, std::move(km)), x.manager,
                            out_stride};
}

}  // namespace mssplace::sparse
