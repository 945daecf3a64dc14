#pragma once
// conv2d: 2-D cross-correlation, NCHW, dilation 1, groups 1 (PyTorch Conv2d).
//   y[n, o, oy, ox] = b[o] + sum_{c,i,j} w[o, c, i, j] * x[n, c, oy*s - p + i, ox*s - p + j]
// with zero padding; Ho = floor((H + 2p - kh) / s) + 1 (likewise Wo).
//
// Implementation: per batch item, im2col (col[c*kh*kw + i*kw + j, oy*Wo + ox])
// followed by one GEMM Y_n[Cout, P] = W[Cout, K] col_n[K, P] (K = Cin*kh*kw,
// P = Ho*Wo). A 1x1 stride-1 unpadded conv is a plain GEMM on X_n[Cin, H*W]
// without im2col. When the batch has at least as many items as threads the
// items are split across the OpenMP pool and each GEMM runs single-threaded;
// otherwise items run in turn and each GEMM uses the whole pool.
// 3x3 stride-1 convs with enough channels take Winograd F(2x2, 3x3) instead
// (kernels/winograd.hpp; the rule is use_winograd below).
#include <algorithm>
#include <cstring>
#include <type_traits>
#include <vector>

#include "mssplace/autograd/context.hpp"
#include "mssplace/core/dispatch.hpp"
#include "mssplace/core/parallel.hpp"
#include "mssplace/kernels/gemm.hpp"
#include "mssplace/kernels/strided.hpp"
#include "mssplace/kernels/winograd.hpp"

namespace mssplace::ops {

struct Conv2dOptions {
  int stride = 1;
  int padding = 0;
};

namespace detail {

struct ConvGeom {
  index_t N, Cin, H, W, Cout, kh, kw, stride, pad, Ho, Wo;
  index_t K() const { return Cin * kh * kw; }
  index_t P() const { return Ho * Wo; }
  bool pointwise() const { return kh == 1 && kw == 1 && stride == 1 && pad == 0; }
};

/// col[K, (oy1-oy0)*Wo] from one image x[Cin, H, W] for output rows [oy0, oy1);
/// out-of-image taps are 0.
template <class T>
void im2col(const T* x, const ConvGeom& g, index_t oy0, index_t oy1, T* col) {
  const index_t H = g.H, W = g.W, Wo = g.Wo, s = g.stride, p = g.pad, Pb = (oy1 - oy0) * Wo;
  for (index_t c = 0; c < g.Cin; ++c) {
    const T* xc = x + c * H * W;
    for (index_t i = 0; i < g.kh; ++i) {
      for (index_t j = 0; j < g.kw; ++j) {
        T* row = col + ((c * g.kh + i) * g.kw + j) * Pb - oy0 * Wo;
        // valid ox: 0 <= ox*s - p + j < W
        const index_t ox0 = std::min(Wo, std::max<index_t>(0, (p - j + s - 1) / s));
        const index_t ox1 = std::max(ox0, std::min(Wo, (W + p - j + s - 1) / s));
        for (index_t oy = oy0; oy < oy1; ++oy) {
          T* r = row + oy * Wo;
          const index_t iy = oy * s - p + i;
          if (iy < 0 || iy >= H) {
            std::fill_n(r, Wo, T(0));
            continue;
          }
          const T* xr = xc + iy * W - p + j;
          std::fill_n(r, ox0, T(0));
          if (s == 1) {
            std::memcpy(r + ox0, xr + ox0, static_cast<std::size_t>(ox1 - ox0) * sizeof(T));
          } else if (std::is_same_v<T, float> && s == 2 && ox1 > ox0) {
            // Stride 2 by vector shuffles (kernels/strided.hpp; a scalar loop here cost conv1
            // 3.5% of the image training step): phase 0 of the row. The blocks read no further
            // than the channel's plane and may write up to the row's end (zero-filled below).
            const T* src = xr + 2 * ox0;
            T* dst[1] = {r + ox0};
            kernels::strided::gather_phases<2, 1>(src, xc + H * W - src, ox1 - ox0, dst, Wo - ox0);
          } else {
            for (index_t ox = ox0; ox < ox1; ++ox) r[ox] = xr[ox * s];
          }
          std::fill(r + ox1, r + Wo, T(0));
        }
      }
    }
  }
}

/// dx[Cin, H, W] += the transpose of im2col (output rows [oy0, oy1)) applied to dcol.
template <class T>
void col2im_add(const T* col, const ConvGeom& g, index_t oy0, index_t oy1, T* dx) {
  const index_t H = g.H, W = g.W, Wo = g.Wo, s = g.stride, p = g.pad, Pb = (oy1 - oy0) * Wo;
  for (index_t c = 0; c < g.Cin; ++c) {
    T* xc = dx + c * H * W;
    for (index_t i = 0; i < g.kh; ++i) {
      for (index_t j = 0; j < g.kw; ++j) {
        const T* row = col + ((c * g.kh + i) * g.kw + j) * Pb - oy0 * Wo;
        const index_t ox0 = std::min(Wo, std::max<index_t>(0, (p - j + s - 1) / s));
        const index_t ox1 = std::max(ox0, std::min(Wo, (W + p - j + s - 1) / s));
        for (index_t oy = oy0; oy < oy1; ++oy) {
          const index_t iy = oy * s - p + i;
          if (iy < 0 || iy >= H) continue;
          const T* r = row + oy * Wo;
          T* xr = xc + iy * W - p + j;
          if (s == 1) {
            for (index_t ox = ox0; ox < ox1; ++ox) xr[ox] += r[ox];
          } else {
            for (index_t ox = ox0; ox < ox1; ++ox) xr[ox * s] += r[ox];
          }
        }
      }
    }
  }
}

/// Output rows per im2col block: the column buffer [K, rows*Wo] is kept near
/// 2 MiB (cache-resident between im2col and the GEMM's packing) while each
/// GEMM keeps >= 320 columns so that packing W is amortised. Measured on the
/// ResNet shapes (1 thread, OpenBLAS): 2 MiB blocks beat whole-image im2col
/// by 3-8% at 64 channels; 256 channels (P = 320) stays one block.
inline index_t& conv_block_floats() {  // tunable (tests force many small blocks)
  static index_t v = index_t{1} << 19;
  return v;
}
inline index_t conv_block_rows(const ConvGeom& g) {
  const index_t min_rows = (320 + g.Wo - 1) / std::max<index_t>(1, g.Wo);
  const index_t target = conv_block_floats() / std::max<index_t>(1, g.K() * g.Wo);
  return std::clamp<index_t>(std::max(target, std::min(min_rows, conv_block_floats())), 1, g.Ho);
}

/// Batch items are split across threads (single-threaded GEMMs) when there are
/// at least this many items per thread; else each GEMM uses the whole pool.
/// 0 forces whole-pool GEMMs (benchmarks compare both).
inline int& conv_items_per_thread() {
  static int v = 1;
  return v;
}

/// Runs f(tid, n_lo, n_hi) over batch items: split across threads when the
/// batch is big enough, else one call (GEMMs inside then use the pool).
template <class F>
int for_batch_items(index_t N, F&& f) {
  const int per = conv_items_per_thread();
  if (per > 0 && !in_parallel() && num_threads() > 1 && N >= index_t(per) * num_threads())
    return parallel_chunks_isa(N, f, per);
  f(0, index_t{0}, N);
  return 1;
}

/// Which algorithm conv2d uses; tests and benchmarks force one path.
enum class ConvAlgo { automatic, im2col, winograd };
inline ConvAlgo& conv_algorithm() {
  static ConvAlgo v = ConvAlgo::automatic;
  return v;
}

/// Winograd F(m x m, 3x3) needs a 3x3 stride-1 kernel. Automatic rule: Winograd
/// once both channel counts reach winograd_min_channels. Measured at 64, 128
/// and 256 channels (0.70-0.93 of oneDNN vs 1.14-1.30 for im2col, 1 thread,
/// docs/performance.md); 16 is a conservative floor (not measured) below which
/// the 16 GEMMs get too thin to amortise the transforms.
inline index_t& winograd_min_channels() {
  static index_t v = 16;
  return v;
}
inline bool use_winograd(const ConvGeom& g) {
  if (g.kh != 3 || g.kw != 3 || g.stride != 1) return false;
  if (conv_algorithm() != ConvAlgo::automatic) return conv_algorithm() == ConvAlgo::winograd;
  return std::min(g.Cin, g.Cout) >= winograd_min_channels();
}
inline kernels::winograd::Geom winograd_geom(const ConvGeom& g) {
  return {g.N, g.Cin, g.H, g.W, g.Cout, g.pad, g.Ho, g.Wo, kernels::winograd::tile_for(g.Ho, g.Wo)};
}

/// conv2d through Winograd (derivations in kernels/winograd.hpp). U = G g G^T is
/// computed once per call and kept for backward (alpha^2/9 of the weights).
template <class T>
Var<T> conv2d_winograd(const Var<T>& x, const Var<T>& w, const Var<T>* bias, const ConvGeom& cg) {
  const kernels::winograd::Geom g = winograd_geom(cg);
  const Tensor<T> xv = x.value();
  Tensor<T> U = Tensor<T>::empty(Shape{g.a2(), g.O, g.C});
  kernels::winograd::weight_transform(w.value().data(), g, U.data());
  Tensor<T> out = Tensor<T>::empty(Shape{g.N, g.O, g.Ho, g.Wo});
  const T* bp = bias ? bias->value().data() : nullptr;
  for_batch_items(g.N, [&](int, index_t lo, index_t hi) {
    kernels::winograd::forward(xv.data(), U.data(), bp, g, lo, hi, out.data());
  });

  auto backward = [x, w, xv, U, g](Context<T>& c, const Tensor<T>& gy, Tensor<T>* gb) {
    const GradSlot<T> gx = c.grad_slot(x);  // fresh: the kernel assigns it (no zero-fill)
    Tensor<T>* gw = c.grad_sink(w);
    const index_t P = g.Ho * g.Wo;
    if (gb)
      for (index_t n = 0; n < g.N; ++n)
        for (index_t o = 0; o < g.O; ++o)
          (*gb)[o] += Eigen::Map<const Eigen::Array<T, Eigen::Dynamic, 1>>(gy.data() + (n * g.O + o) * P, P).sum();
    if (!gx && !gw) return;
    // Per-thread partial dU, assigned by the kernel (no zero-fill), combined in thread order:
    // deterministic. The combine runs on the pool: dU is 9.4 MB at 256 channels.
    std::vector<Tensor<T>> du(static_cast<std::size_t>(std::max(1, num_threads())));
    const int nt = for_batch_items(g.N, [&](int tid, index_t lo, index_t hi) {
      T* dU = nullptr;
      if (gw) {
        du[static_cast<std::size_t>(tid)] = Tensor<T>::empty(U.shape());
        dU = du[static_cast<std::size_t>(tid)].data();
      }
      kernels::winograd::backward(xv.data(), gy.data(), U.data(), g, lo, hi, dU, gx ? gx->data() : nullptr,
                                  gx && gx.fresh, true);  // fresh: assigned, every element once at least
    });
    if (!gw) return;
    if (nt > 1) {
      T* d0 = du[0].data();
      parallel_chunks_isa(du[0].numel(), [&](int, index_t lo, index_t hi) {
        for (int t = 1; t < nt; ++t) {
          const T* dt = du[static_cast<std::size_t>(t)].data();
          for (index_t i = lo; i < hi; ++i) d0[i] += dt[i];
        }
      }, 1 << 14);
    }
    kernels::winograd::weight_transform_adjoint(du[0].data(), g, gw->data());
  };
  if (!bias)
    return x.context().record("conv2d", std::move(out), {x, w},
                              [backward](Context<T>& c, const Tensor<T>& gy) { backward(c, gy, nullptr); });
  Var<T> b = *bias;
  return x.context().record("conv2d", std::move(out), {x, w, b},
                            [backward, b](Context<T>& c, const Tensor<T>& gy) { backward(c, gy, c.grad_sink(b)); });
}

}  // namespace detail

/// x [N, Cin, H, W], w [Cout, Cin, kh, kw], bias [Cout] or nullptr -> [N, Cout, Ho, Wo].
///
/// Backward, per item n with col_n = im2col(x_n) and G_n = dL/dy_n as [Cout, P]:
///   y_n = W col_n + b 1^T  =>  dW += G_n col_n^T,  db += G_n 1 (row sums),
///   dcol_n = W^T G_n,  dx_n += col2im(dcol_n)  (col2im is im2col's transpose:
///   every tap that read x[c, iy, ix] sends its gradient back there).
/// col_n is recomputed in backward instead of stored (it is K/Cin times x).
template <class T>
/// (bias is a non-deduced context, so a literal nullptr works.)
Var<T> conv2d(const Var<T>& x, const Var<T>& w, const std::type_identity_t<Var<T>>* bias, Conv2dOptions o = {}) {
  check_rank("conv2d", "input", x.shape(), 4);
  check_rank("conv2d", "weight", w.shape(), 4);
  MSSPLACE_CHECK(o.stride >= 1 && o.padding >= 0, ValueError, "conv2d: stride ", o.stride, " and padding ",
                 o.padding, " must be >= 1 and >= 0");
  MSSPLACE_CHECK(x.dim(1) == w.dim(1), ShapeError, "conv2d: input ", x.shape().str(), " has ", x.dim(1),
                 " channels but weight ", w.shape().str(), " expects ", w.dim(1));
  if (bias) check_shape("conv2d", "bias", bias->shape(), Shape{w.dim(0)});
  detail::ConvGeom g{x.dim(0), x.dim(1), x.dim(2), x.dim(3), w.dim(0), w.dim(2), w.dim(3), o.stride, o.padding, 0, 0};
  MSSPLACE_CHECK(g.H + 2 * g.pad >= g.kh && g.W + 2 * g.pad >= g.kw, ShapeError, "conv2d: input ", x.shape().str(),
                 " with padding ", g.pad, " is smaller than the kernel ", w.shape().str());
  g.Ho = (g.H + 2 * g.pad - g.kh) / g.stride + 1;
  g.Wo = (g.W + 2 * g.pad - g.kw) / g.stride + 1;
  if (detail::use_winograd(g)) return detail::conv2d_winograd(x, w, bias, g);

  auto& ctx = x.context();
  const Tensor<T> xv = x.value(), wv = w.value();
  Tensor<T> out = Tensor<T>::empty(Shape{g.N, g.Cout, g.Ho, g.Wo});
  const index_t K = g.K(), P = g.P(), in_item = g.Cin * g.H * g.W, out_item = g.Cout * P;
  const T* bp = bias ? bias->value().data() : nullptr;
  T* yp = out.data();
  const index_t rb = detail::conv_block_rows(g);
  detail::for_batch_items(g.N, [&](int, index_t lo, index_t hi) {
    Tensor<T> col = g.pointwise() ? Tensor<T>() : Tensor<T>::empty(Shape{K, rb * g.Wo});
    for (index_t n = lo; n < hi; ++n) {
      const T* xn = xv.data() + n * in_item;
      T* yn = yp + n * out_item;
      if (g.pointwise()) {
        kernels::gemm<T>(false, false, g.Cout, P, K, T(1), wv.data(), K, xn, P, T(0), yn, P);
      } else {
        for (index_t oy0 = 0; oy0 < g.Ho; oy0 += rb) {
          const index_t oy1 = std::min(g.Ho, oy0 + rb), Pb = (oy1 - oy0) * g.Wo;
          detail::im2col(xn, g, oy0, oy1, col.data());
          kernels::gemm<T>(false, false, g.Cout, Pb, K, T(1), wv.data(), K, col.data(), Pb, T(0), yn + oy0 * g.Wo, P);
        }
      }
      if (bp)
        for (index_t co = 0; co < g.Cout; ++co) {
          T* r = yn + co * P;
          const T b = bp[co];
          for (index_t q = 0; q < P; ++q) r[q] += b;
        }
    }
  });

  auto backward = [x, w, xv, wv, g](Context<T>& c, const Tensor<T>& gy, Tensor<T>* gb) {
    const GradSlot<T> gx = c.grad_slot(x);  // fresh: assign (pointwise) or zero per item first
    Tensor<T>* gw = c.grad_sink(w);
    const index_t K = g.K(), P = g.P(), in_item = g.Cin * g.H * g.W, out_item = g.Cout * P;
    if (gb) {  // db[o] += sum over n and pixels of gy
      for (index_t n = 0; n < g.N; ++n)
        for (index_t co = 0; co < g.Cout; ++co)
          (*gb)[co] += Eigen::Map<const Eigen::Array<T, Eigen::Dynamic, 1>>(gy.data() + n * out_item + co * P, P).sum();
    }
    if (!gx && !gw) return;
    // Per-thread partial dW (combined in thread order: deterministic).
    std::vector<Tensor<T>> dw_part(static_cast<std::size_t>(std::max(1, num_threads())));
    const int nt = detail::for_batch_items(g.N, [&](int tid, index_t lo, index_t hi) {
      Tensor<T> col, dcol;
      T* dw = nullptr;
      if (gw) {
        if (tid == 0 && lo == 0 && hi == g.N) {
          dw = gw->data();  // one chunk: accumulate straight into the gradient
        } else {
          dw_part[static_cast<std::size_t>(tid)] = Tensor<T>(wv.shape());
          dw = dw_part[static_cast<std::size_t>(tid)].data();
        }
      }
      const index_t rb = detail::conv_block_rows(g);
      if (!g.pointwise()) {
        if (gw) col = Tensor<T>::empty(Shape{K, rb * g.Wo});
        if (gx) dcol = Tensor<T>::empty(Shape{K, rb * g.Wo});
      }
      for (index_t n = lo; n < hi; ++n) {
        const T* gyn = gy.data() + n * out_item;
        const T* xn = xv.data() + n * in_item;
        T* gxn = gx ? gx->data() + n * in_item : nullptr;
        if (g.pointwise()) {
          if (gw) kernels::gemm<T>(false, true, g.Cout, K, P, T(1), gyn, P, xn, P, T(1), dw, K);
          if (gx) kernels::gemm<T>(true, false, K, P, g.Cout, T(1), wv.data(), K, gyn, P, gx.fresh ? T(0) : T(1), gxn, P);
          continue;
        }
        if (gx && gx.fresh) std::fill(gxn, gxn + in_item, T(0));
        for (index_t oy0 = 0; oy0 < g.Ho; oy0 += rb) {
          const index_t oy1 = std::min(g.Ho, oy0 + rb), Pb = (oy1 - oy0) * g.Wo;
          const T* gyb = gyn + oy0 * g.Wo;  // G_n[:, block], leading dimension P
          if (gw) {
            detail::im2col(xn, g, oy0, oy1, col.data());
            kernels::gemm<T>(false, true, g.Cout, K, Pb, T(1), gyb, P, col.data(), Pb, T(1), dw, K);
          }
          if (gx) {
            kernels::gemm<T>(true, false, K, Pb, g.Cout, T(1), wv.data(), K, gyb, P, T(0), dcol.data(), Pb);
            detail::col2im_add(dcol.data(), g, oy0, oy1, gxn);
          }
        }
      }
    });
    if (gw && nt > 1)
      for (int t = 0; t < nt; ++t)
        if (dw_part[static_cast<std::size_t>(t)].defined()) gw->array() += dw_part[static_cast<std::size_t>(t)].array();
  };
  if (!bias)
    return ctx.record("conv2d", std::move(out), {x, w},
                      [backward](Context<T>& c, const Tensor<T>& gy) { backward(c, gy, nullptr); });
  Var<T> b = *bias;
  return ctx.record("conv2d", std::move(out), {x, w, b},
                    [backward, b](Context<T>& c, const Tensor<T>& gy) { backward(c, gy, c.grad_sink(b)); });
}

}  // namespace mssplace::ops
