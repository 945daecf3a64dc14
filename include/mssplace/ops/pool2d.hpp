#pragma once
// max_pool2d over NCHW (PyTorch MaxPool2d, dilation 1, floor mode):
//   y[n, c, oy, ox] = max over the kernel window at (oy*s - p, ox*s - p),
// padding counts as -inf (it is never selected), Ho = floor((H + 2p - k)/s) + 1.
// Ties pick the first maximum in row-major window order, as PyTorch does;
// NaN propagates (the last NaN in the window is selected, like PyTorch's CPU kernel).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <vector>

#include "mssplace/autograd/context.hpp"
#include "mssplace/core/allocator.hpp"
#include "mssplace/core/dispatch.hpp"
#include "mssplace/core/parallel.hpp"

namespace mssplace::ops {

struct Pool2dOptions {
  int kernel = 3;
  int stride = 2;
  int padding = 1;
};

/// x [N, C, H, W] -> [N, C, Ho, Wo].
/// Backward: y = x[argmax], so dx[argmax] += g for each output (the
/// argmax index within its plane is recorded in forward; overlapping windows
/// that share a maximum add up).
template <class T>
Var<T> max_pool2d(const Var<T>& x, Pool2dOptions o = {}) {
  check_rank("max_pool2d", "input", x.shape(), 4);
  MSSPLACE_CHECK(o.kernel >= 1 && o.stride >= 1 && o.padding >= 0 && 2 * o.padding <= o.kernel, ValueError,
                 "max_pool2d: kernel ", o.kernel, ", stride ", o.stride, ", padding ", o.padding,
                 ": need kernel >= 1, stride >= 1, 0 <= padding <= kernel/2");
  const index_t N = x.dim(0), C = x.dim(1), H = x.dim(2), W = x.dim(3);
  const index_t k = o.kernel, s = o.stride, p = o.padding;
  MSSPLACE_CHECK(H + 2 * p >= k && W + 2 * p >= k, ShapeError, "max_pool2d: input ", x.shape().str(),
                 " with padding ", p, " is smaller than the kernel ", k, "x", k);
  const index_t Ho = (H + 2 * p - k) / s + 1, Wo = (W + 2 * p - k) / s + 1;
  auto& ctx = x.context();
  const Tensor<T> xv = x.value();
  Tensor<T> out = Tensor<T>::empty(Shape{N, C, Ho, Wo});
  const bool keep = ctx.grad_enabled() && x.requires_grad();
  // From the tensor pool and not zero-filled (every output's argmax is written below): at
  // layer1 of a batch-8 step the indices are 10 MB, which a vector would page-fault in and
  // clear on one thread, every step, before the parallel pass.
  auto arg = keep ? pooled_array<std::int32_t>(static_cast<std::size_t>(out.numel())) : std::shared_ptr<std::int32_t[]>();
  const T* xp = xv.data();
  T* yp = out.data();
  std::int32_t* ap = arg ? arg.get() : nullptr;
  // Separable: a horizontal pass (max over the window's columns, per input
  // row) then a vertical pass over rows, both with branch-free selects; the
  // first maximum in row-major window order is the first row's first column
  // that reaches the max, which is what the strict '>' in both passes keeps.
  parallel_for_isa(0, N * C, [&](index_t plane) {
    thread_local std::vector<T> hval;
    thread_local std::vector<std::int32_t> hcol, rowidx;
    hval.resize(static_cast<std::size_t>(H * Wo));
    hcol.resize(static_cast<std::size_t>(H * Wo));
    rowidx.resize(static_cast<std::size_t>(Wo));
    const T* xc = xp + plane * H * W;
    for (index_t iy = 0; iy < H; ++iy) {
      const T* xr = xc + iy * W;
      T* hv = hval.data() + iy * Wo;
      std::int32_t* hc = hcol.data() + iy * Wo;
      for (index_t ox = 0; ox < Wo; ++ox) {
        hv[ox] = -std::numeric_limits<T>::infinity();
        hc[ox] = static_cast<std::int32_t>(std::max<index_t>(0, ox * s - p));
      }
      for (index_t j = 0; j < k; ++j) {  // taps in order: the strict '>' keeps the first maximum
        const index_t ox0 = std::min(Wo, std::max<index_t>(0, (p - j + s - 1) / s));
        const index_t ox1 = std::max(ox0, std::min(Wo, (W + p - j + s - 1) / s));
        const T* xj = xr + j - p;
        for (index_t ox = ox0; ox < ox1; ++ox) {  // independent across ox: vectorises
          const T v = xj[ox * s];
          const bool take = v > hv[ox] || v != v;  // NaN propagates, like PyTorch
          hv[ox] = take ? v : hv[ox];
          hc[ox] = take ? static_cast<std::int32_t>(ox * s + j - p) : hc[ox];
        }
      }
    }
    T* yc = yp + plane * Ho * Wo;
    std::int32_t* ac = ap ? ap + plane * Ho * Wo : nullptr;
    for (index_t oy = 0; oy < Ho; ++oy) {
      const index_t y0 = std::max<index_t>(0, oy * s - p), y1 = std::min(H, oy * s - p + k);
      T* yr = yc + oy * Wo;
      std::int32_t* ri = ac ? ac + oy * Wo : rowidx.data();  // scratch when no argmax is kept
      const T* h0 = hval.data() + y0 * Wo;
      const std::int32_t* c0 = hcol.data() + y0 * Wo;
      const auto base0 = static_cast<std::int32_t>(y0 * W);
      for (index_t ox = 0; ox < Wo; ++ox) {
        yr[ox] = h0[ox];
        ri[ox] = base0 + c0[ox];
      }
      for (index_t iy = y0 + 1; iy < y1; ++iy) {
        const T* hr = hval.data() + iy * Wo;
        const std::int32_t* cr = hcol.data() + iy * Wo;
        const auto base = static_cast<std::int32_t>(iy * W);
        for (index_t ox = 0; ox < Wo; ++ox) {
          const T v = hr[ox];
          const bool take = v > yr[ox] || v != v;
          yr[ox] = take ? v : yr[ox];
          ri[ox] = take ? base + cr[ox] : ri[ox];
        }
      }
    }
  });
  return ctx.record("max_pool2d", std::move(out), {x}, [x, arg, H, W, Ho, Wo](Context<T>& c, const Tensor<T>& g) {
    auto gx = c.grad_slot(x);
    if (!gx || !arg) return;
    const index_t planes = g.numel() / (Ho * Wo);
    const std::int32_t* ap = arg.get();
    const T* gp = g.data();
    T* dp = gx->data();
    const bool fresh = gx.fresh;
    parallel_for_isa(0, planes, [&](index_t plane) {
      T* dc = dp + plane * H * W;
      if (fresh) std::fill(dc, dc + H * W, T(0));  // zero the plane just before scattering into it
      const index_t o0 = plane * Ho * Wo;
      for (index_t q = 0; q < Ho * Wo; ++q) dc[ap[o0 + q]] += gp[o0 + q];
    });
  });
}

}  // namespace mssplace::ops
