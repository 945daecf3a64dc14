#pragma once
// max_pool2d over NCHW (PyTorch MaxPool2d, dilation 1, floor mode):
//   y[n, c, oy, ox] = max over the kernel window at (oy*s - p, ox*s - p),
// padding counts as -inf (it is never selected), Ho = floor((H + 2p - k)/s) + 1.
// Ties pick the first maximum in row-major window order, as PyTorch does;
// NaN propagates (a NaN in the window is selected).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <vector>

#include "mssplace/autograd/context.hpp"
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
  auto arg = keep ? std::make_shared<std::vector<std::int32_t>>(static_cast<std::size_t>(out.numel()))
                  : std::shared_ptr<std::vector<std::int32_t>>();
  const T* xp = xv.data();
  T* yp = out.data();
  std::int32_t* ap = arg ? arg->data() : nullptr;
  parallel_for(0, N * C, [&](index_t plane) {
    const T* xc = xp + plane * H * W;
    T* yc = yp + plane * Ho * Wo;
    std::int32_t* ac = ap ? ap + plane * Ho * Wo : nullptr;
    for (index_t oy = 0; oy < Ho; ++oy) {
      const index_t y0 = std::max<index_t>(0, oy * s - p), y1 = std::min(H, oy * s - p + k);
      for (index_t ox = 0; ox < Wo; ++ox) {
        const index_t x0 = std::max<index_t>(0, ox * s - p), x1 = std::min(W, ox * s - p + k);
        T best = -std::numeric_limits<T>::infinity();
        index_t bi = y0 * W + x0;
        for (index_t iy = y0; iy < y1; ++iy)
          for (index_t ix = x0; ix < x1; ++ix) {
            const T v = xc[iy * W + ix];
            if (v > best || std::isnan(v)) {
              best = v;
              bi = iy * W + ix;
              if (std::isnan(v)) iy = y1 - 1, ix = x1 - 1;  // stop scanning: NaN wins
            }
          }
        yc[oy * Wo + ox] = best;
        if (ac) ac[oy * Wo + ox] = static_cast<std::int32_t>(bi);
      }
    }
  });
  return ctx.record("max_pool2d", std::move(out), {x}, [x, arg, H, W, Ho, Wo](Context<T>& c, const Tensor<T>& g) {
    Tensor<T>* gx = c.grad_sink(x);
    if (!gx || !arg) return;
    const index_t planes = g.numel() / (Ho * Wo);
    const std::int32_t* ap = arg->data();
    const T* gp = g.data();
    T* dp = gx->data();
    parallel_for(0, planes, [&](index_t plane) {
      T* dc = dp + plane * H * W;
      const index_t o0 = plane * Ho * Wo;
      for (index_t q = 0; q < Ho * Wo; ++q) dc[ap[o0 + q]] += gp[o0 + q];
    });
  });
}

}  // namespace mssplace::ops
