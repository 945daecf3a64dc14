#pragma once
// batch_norm over [N, C] or [N, C, H, W] (PyTorch BatchNorm1d / BatchNorm2d).
// Statistics per channel c over the M = N*H*W values of that channel.
//   train: mu = mean, var = biased variance (divides by M), used to normalise;
//          running_mean = (1-m) running_mean + m mu,
//          running_var  = (1-m) running_var  + m var * M/(M-1)   (unbiased);
//   eval:  mu, var = running_mean, running_var (constants).
//   y = (x - mu) / sqrt(var + eps) * weight[c] + bias[c].
// [N, C] (also the sparse engine's feature matrices) runs row by row, vectorised over
// channels, with the train statistics in one pass (E[x^2] - mu^2 in double); [N, C, H, W]
// takes them in one pass too, over x shifted by a value of each channel, and runs one task
// per channel: statistics then normalisation (forward), sums then dx (backward), so the
// second pass reads the channel from L2. Either way the sums are taken in a fixed order:
// results do not depend on the thread count.
// batch_norm_relu(x, ..., residual) = relu(batch_norm(x) + residual) in one op (ResNet's
// conv-bn-relu and conv-bn-add-relu when training; inference folds BN into the conv instead,
// ops/conv2d_fused.hpp).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <type_traits>
#include <vector>

#include "mssplace/autograd/context.hpp"
#include "mssplace/core/dispatch.hpp"
#include "mssplace/core/parallel.hpp"
#include "mssplace/core/scratch.hpp"

namespace mssplace::ops {

struct BatchNormOptions {
  double momentum = 0.1;
  double eps = 1e-5;
};

namespace detail {

/// The [N, C, S] view of a batch-norm input (S = H*W, or 1 for [N, C]).
template <class T>
using UArray = Eigen::Map<Eigen::Array<T, Eigen::Dynamic, 1>>;  // unaligned: runs start anywhere
template <class T>
using CUArray = Eigen::Map<const Eigen::Array<T, Eigen::Dynamic, 1>>;

struct BnGeom {
  index_t N, C, S;
};

/// a[0] += sum (x - K), a[1] += sum (x - K)^2 over the run x[0, n) (the second sum reads
/// the run from cache: one pass over memory).
template <class T>
void shifted_sums(const T* x, index_t n, T K, double* a) {
  const auto d = CUArray<T>(x, n) - K;
  a[0] += static_cast<double>(d.sum());
  a[1] += static_cast<double>(d.square().sum());
}

/// [N, C] (S = 1): channel runs have length 1, so the kernels go row by row instead
/// (vectorised over channels). f(row, double* s, double* q) adds row's terms to the
/// per-channel sums s[c], q[c]; returns them as acc[2c], acc[2c+1].
/// One block of rows per thread, partials combined in thread order: deterministic.
template <class F>
std::vector<double> bn_row_reduce(const BnGeom& g, F&& f) {
  const auto C = static_cast<std::size_t>(g.C);
  std::vector<std::vector<double>> part(static_cast<std::size_t>(std::max(1, num_threads())));
  const int nt = parallel_chunks_isa(g.N, [&](int t, index_t lo, index_t hi) {
    auto& a = part[static_cast<std::size_t>(t)];
    a.assign(2 * C, 0.0);
    for (index_t n = lo; n < hi; ++n) f(n, a.data(), a.data() + C);
  }, 2048);
  std::vector<double> acc(2 * C, 0.0);
  for (int t = 0; t < nt; ++t)
    for (std::size_t c = 0; c < C; ++c) {
      acc[2 * c] += part[static_cast<std::size_t>(t)][c];
      acc[2 * c + 1] += part[static_cast<std::size_t>(t)][C + c];
    }
  return acc;
}
/// [N, C]: runs f(row) for every row, in parallel.
template <class F>
void bn_row_apply(const BnGeom& g, F&& f) {
  parallel_chunks_isa(g.N, [&](int, index_t lo, index_t hi) {
    for (index_t n = lo; n < hi; ++n) f(n);
  }, 2048);
}

/// out = g where y > 0, else 0 (ReLU's backward from its output). Both loads unconditional,
/// so the loop vectorises to a compare and a blend.
template <class T>
void relu_gate(const T* __restrict y, const T* __restrict g, T* __restrict out, index_t n) {
  for (index_t i = 0; i < n; ++i) {
    const T gv = g[i], yv = y[i];
    out[i] = yv > T(0) ? gv : T(0);
  }
}

/// Channel c's mean and inverse std from its sums s1 = sum (x - K), s2 = sum (x - K)^2 over M
/// values (var = E[d^2] - E[d]^2), and the running buffers' update.
template <class T>
void bn_channel_stats(index_t c, double K, double s1, double s2, index_t M, Tensor<T>& running_mean,
                      Tensor<T>& running_var, const BatchNormOptions& o, double& mean, double& istd) {
  const double d1 = s1 / double(M), m = o.momentum;
  mean = K + d1;
  const double var = std::max(0.0, s2 / double(M) - d1 * d1);
  istd = 1.0 / std::sqrt(var + o.eps);
  running_mean[c] = static_cast<T>((1 - m) * double(running_mean[c]) + m * mean);
  running_var[c] = static_cast<T>((1 - m) * double(running_var[c]) + m * var * double(M) / double(M - 1));
}

/// Channel c's mean and inverse std from the running buffers (eval).
template <class T>
void bn_running_stats(index_t c, const Tensor<T>& running_mean, const Tensor<T>& running_var, const BatchNormOptions& o,
                      double& mean, double& istd) {
  mean = double(running_mean[c]);
  istd = 1.0 / std::sqrt(double(running_var[c]) + o.eps);
}

/// [N, C]: per-channel mean and inverse std (double) of x: the batch's in training (one pass,
/// var = E[x^2] - mean^2 in double; updating the running buffers), else the running buffers'.
template <class T>
void bn_row_statistics(const T* xp, const BnGeom& g, bool train, Tensor<T>& running_mean, Tensor<T>& running_var,
                       const BatchNormOptions& o, std::vector<double>& mean, std::vector<double>& istd) {
  const index_t C = g.C;
  mean.assign(static_cast<std::size_t>(C), 0.0);
  istd.assign(static_cast<std::size_t>(C), 0.0);
  if (!train) {
    for (index_t c = 0; c < C; ++c)
      bn_running_stats(c, running_mean, running_var, o, mean[static_cast<std::size_t>(c)], istd[static_cast<std::size_t>(c)]);
    return;
  }
  const auto s = bn_row_reduce(g, [&](index_t n, double* s1, double* s2) {
    const T* x = xp + n * C;
    for (index_t c = 0; c < C; ++c) {
      s1[c] += x[c];
      s2[c] += double(x[c]) * x[c];
    }
  });
  for (index_t c = 0; c < C; ++c) {
    const auto k = static_cast<std::size_t>(c);
    bn_channel_stats(c, 0.0, s[2 * k], s[2 * k + 1], g.N, running_mean, running_var, o, mean[k], istd[k]);
  }
}

/// Shapes and options of a batch-norm call; returns its [N, C, S] view.
template <class T>
BnGeom bn_check(const char* name, const Shape& xs, const Var<T>& weight, const Var<T>& bias,
                const Tensor<T>& running_mean, const Tensor<T>& running_var, const BatchNormOptions& o, bool train) {
  MSSPLACE_CHECK(xs.rank() == 2 || xs.rank() == 4, ShapeError, name, ": input has shape ", xs.str(),
                 ", expected [N, C] or [N, C, H, W]");
  const index_t C = xs[1];
  check_shape(name, "weight", weight.shape(), Shape{C});
  check_shape(name, "bias", bias.shape(), Shape{C});
  check_shape(name, "running_mean", running_mean.shape(), Shape{C});
  check_shape(name, "running_var", running_var.shape(), Shape{C});
  MSSPLACE_CHECK(o.eps > 0 && o.momentum >= 0 && o.momentum <= 1, ValueError, name, ": eps ", o.eps,
                 " must be > 0 and momentum ", o.momentum, " in [0, 1]");
  const BnGeom g{xs[0], C, xs.rank() == 4 ? xs[2] * xs[3] : 1};
  MSSPLACE_CHECK(!train || g.N * g.S > 1, ValueError, name,
                 ": expected more than 1 value per channel when training, got input ", xs.str());
  return g;
}

/// The op behind batch_norm (Relu false: y = z) and batch_norm_relu (y = max(0, z + r)),
/// z = x a[c] + b[c]. Relu's backward gates g by y > 0 (the same as by z + r > 0) on the
/// fly in both of batch norm's passes over g, so neither z nor a gated copy of g is stored.
template <bool Relu, class T>
Var<T> bn_op(const char* name, const Var<T>& x, const Var<T>& weight, const Var<T>& bias, Tensor<T>& running_mean,
             Tensor<T>& running_var, const BatchNormOptions& o, const Var<T>* residual) {
  auto& ctx = x.context();
  const bool train = ctx.training();
  const Shape& xs = x.shape();
  const BnGeom g = bn_check(name, xs, weight, bias, running_mean, running_var, o, train);
  if (residual) check_shape(name, "residual", residual->shape(), xs);
  const index_t C = g.C, M = g.N * g.S;
  const Tensor<T> xv = x.value();
  const T* xp = xv.data();
  std::vector<double> mean(static_cast<std::size_t>(C)), istd(static_cast<std::size_t>(C));
  std::vector<T> a(static_cast<std::size_t>(C)), b(static_cast<std::size_t>(C));
  auto scale_shift = [&](std::size_t k) {  // z = x a + b
    const double ak = double(weight.value()[static_cast<index_t>(k)]) * istd[k];
    a[k] = static_cast<T>(ak);
    b[k] = static_cast<T>(double(bias.value()[static_cast<index_t>(k)]) - mean[k] * ak);
  };
  Tensor<T> out = Tensor<T>::empty(xs);
  T* yp = out.data();
  const T* rp = residual ? residual->value().data() : nullptr;
  if (g.S == 1) {
    bn_row_statistics(xp, g, train, running_mean, running_var, o, mean, istd);
    for (std::size_t k = 0; k < a.size(); ++k) scale_shift(k);
    bn_row_apply(g, [&, C](index_t n) {
      const T* xr = xp + n * C;
      T* y = yp + n * C;
      for (index_t c = 0; c < C; ++c) y[c] = xr[c] * a[static_cast<std::size_t>(c)] + b[static_cast<std::size_t>(c)];
      if constexpr (Relu)
        for (index_t c = 0; c < C; ++c) y[c] = std::max(T(0), rp ? y[c] + rp[n * C + c] : y[c]);
    });
  } else {
    // One task per channel: its statistics (one pass over x shifted by the channel's first
    // value: the shift keeps E[d]^2 comparable to var, so nothing cancels the way
    // E[x^2] - mu^2 does when |mu| >> std), then z over the same N runs while they are
    // still in L2 (a channel is N*S values, 160 KB at layer1 of a batch-8 256x320 step).
    parallel_for_isa(0, C, [&](index_t c) {
      const auto k = static_cast<std::size_t>(c);
      if (train) {
        double acc[2] = {0.0, 0.0};
        const T K = xp[c * g.S];
        for (index_t n = 0; n < g.N; ++n) shifted_sums(xp + (n * C + c) * g.S, g.S, K, acc);
        bn_channel_stats(c, double(K), acc[0], acc[1], M, running_mean, running_var, o, mean[k], istd[k]);
      } else {
        bn_running_stats(c, running_mean, running_var, o, mean[k], istd[k]);
      }
      scale_shift(k);
      for (index_t n = 0; n < g.N; ++n) {
        const index_t off = (n * C + c) * g.S, len = g.S;
        const auto z = CUArray<T>(xp + off, len) * a[k] + b[k];
        if constexpr (!Relu)
          UArray<T>(yp + off, len) = z;
        else if (rp)
          UArray<T>(yp + off, len) = (z + CUArray<T>(rp + off, len)).max(T(0));
        else
          UArray<T>(yp + off, len) = z.max(T(0));
      }
    });
  }

  // Backward (per channel, M values, xhat = (x - mu) * istd, istd = 1/sqrt(var+eps)), with
  // g the gradient reaching z (for Relu: gy where y > 0, else 0; also the residual's gradient):
  //   dweight += sum g*xhat,  dbias += sum g.
  //   eval (mu, var constant): dx += g * weight * istd.
  //   train (mu, var depend on x): with dxhat = g*weight,
  //     dvar = sum dxhat (x-mu) * (-1/2) istd^3,  dmu = -istd sum dxhat  (the dvar term
  //     through mu vanishes since sum (x-mu) = 0), dx = dxhat istd + dvar 2(x-mu)/M + dmu/M
  //     = weight istd (g - sum(g)/M - xhat sum(g xhat)/M).
  const Tensor<T> wv = weight.value();
  const Tensor<T> yv = Relu ? out : Tensor<T>();  // shallow: the gate
  const Var<T> rvar = residual ? *residual : Var<T>();
  auto backward = [x, weight, bias, rvar, xv, wv, yv, g, M, train, mean = std::move(mean), istd = std::move(istd)](
                      Context<T>& c, const Tensor<T>& gy) {
    const GradSlot<T> gx = c.grad_slot(x);  // fresh: assign dx, else add
    const GradSlot<T> gr = Relu && rvar.defined() ? c.grad_slot(rvar) : GradSlot<T>{};  // after gx: may alias it
    Tensor<T>* gw = c.grad_sink(weight);
    Tensor<T>* gb = c.grad_sink(bias);
    const T* xp = xv.data();
    const T* gp = gy.data();
    const T* yp = Relu ? yv.data() : nullptr;
    std::vector<T> mu(mean.size());
    for (std::size_t k = 0; k < mu.size(); ++k) mu[k] = static_cast<T>(mean[k]);
    const index_t C = g.C;
    // The gated gradient of [off, off + len): gp itself without Relu, else a per-thread copy.
    auto gated = [&](index_t off, index_t len) -> const T* {
      if constexpr (!Relu) return gp + off;
      T* buf = thread_scratch<T>(static_cast<std::size_t>(len));  // aligned: see core/scratch.hpp
      relu_gate(yp + off, gp + off, buf, len);
      return buf;
    };
    T* dxp = gx ? gx->data() : nullptr;
    T* drp = gr ? gr->data() : nullptr;
    const bool fresh = gx.fresh, rfresh = gr.fresh;
    // Channel k from its sums sg = sum g, sgx = sum g*(x - mu): dweight, dbias, and the
    // constants of dx = k1 g + k2 (x - mu) + k3.
    std::vector<T> k1(static_cast<std::size_t>(g.C)), k2(k1.size()), k3(k1.size());
    auto finish = [&](std::size_t k, double sg, double sgx) {
      const auto ch = static_cast<index_t>(k);
      if (gw) (*gw)[ch] += static_cast<T>(sgx * istd[k]);  // sum g*xhat
      if (gb) (*gb)[ch] += static_cast<T>(sg);
      const double A = double(wv[ch]) * istd[k];
      k1[k] = static_cast<T>(A);
      k2[k] = train ? static_cast<T>(-A * istd[k] * (sgx * istd[k]) / double(M)) : T(0);
      k3[k] = train ? static_cast<T>(-A * sg / double(M)) : T(0);
    };
    // One run [off, off + len) of channel k: dx (and the residual's gradient) from it.
    auto run = [&](std::size_t k, index_t off, index_t len) {
      const T* gg = gated(off, len);
      if (dxp) {
        const auto v = CUArray<T>(gg, len) * k1[k] + (CUArray<T>(xp + off, len) - mu[k]) * k2[k] + k3[k];
        if (fresh)
          UArray<T>(dxp + off, len) = v;
        else
          UArray<T>(dxp + off, len) += v;
      }
      if (drp) {  // after dx: the residual may be x itself
        if (rfresh)
          UArray<T>(drp + off, len) = CUArray<T>(gg, len);
        else
          UArray<T>(drp + off, len) += CUArray<T>(gg, len);
      }
    };
    if (g.S == 1) {  // [N, C]: the sums, then one fused loop over each row, the row gated once
      const auto sums = bn_row_reduce(g, [&](index_t n, double* s1, double* s2) {
        const T* xr = xp + n * C;
        const T* gr = gated(n * C, C);
        for (index_t c = 0; c < C; ++c) {
          s1[c] += gr[c];
          s2[c] += double(gr[c]) * double(xr[c] - mu[static_cast<std::size_t>(c)]);
        }
      });
      for (std::size_t k = 0; k < k1.size(); ++k) finish(k, sums[2 * k], sums[2 * k + 1]);
      if (!dxp && !drp) return;
      bn_row_apply(g, [&](index_t n) {
        const T* xr = xp + n * C;
        const T* gg = gated(n * C, C);
        if (dxp) {
          T* dx = dxp + n * C;
          for (index_t c = 0; c < C; ++c) {
            const auto k = static_cast<std::size_t>(c);
            const T v = gg[c] * k1[k] + (xr[c] - mu[k]) * k2[k] + k3[k];
            dx[c] = fresh ? v : dx[c] + v;
          }
        }
        if (drp) {  // after dx: the residual may be x itself
          T* dr = drp + n * C;
          for (index_t c = 0; c < C; ++c) dr[c] = rfresh ? gg[c] : dr[c] + gg[c];
        }
      });
      return;
    }
    // [N, C, S]: one task per channel, its sums then dx over the same runs while they are in L2
    // (the channel's g, x and y: 480 KB at layer1 of a batch-8 256x320 step).
    parallel_for_isa(0, C, [&](index_t ch) {
      const auto k = static_cast<std::size_t>(ch);
      double acc[2] = {0.0, 0.0};
      for (index_t n = 0; n < g.N; ++n) {
        const index_t off = (n * C + ch) * g.S;
        const auto gg = CUArray<T>(gated(off, g.S), g.S);
        acc[0] += static_cast<double>(gg.sum());
        acc[1] += static_cast<double>((gg * (CUArray<T>(xp + off, g.S) - mu[k])).sum());
      }
      finish(k, acc[0], acc[1]);
      if (dxp || drp)
        for (index_t n = 0; n < g.N; ++n) run(k, (n * C + ch) * g.S, g.S);
    });
  };
  if (residual) return ctx.record(name, std::move(out), {x, weight, bias, *residual}, std::move(backward));
  return ctx.record(name, std::move(out), {x, weight, bias}, std::move(backward));
}

}  // namespace detail

/// PyTorch's batch_norm: y = (x - mu) / sqrt(var + eps) * weight[c] + bias[c] (see the top).
template <class T>
Var<T> batch_norm(const Var<T>& x, const Var<T>& weight, const Var<T>& bias, Tensor<T>& running_mean,
                  Tensor<T>& running_var, BatchNormOptions o = {}) {
  return detail::bn_op<false, T>("batch_norm", x, weight, bias, running_mean, running_var, o, nullptr);
}

/// relu(batch_norm(x) + residual) (residual optional, of x's shape) in one op: the
/// ResNet pattern conv-bn-relu and conv-bn-add-relu in training, one pass over memory
/// forward instead of three and no intermediate z, z + r or their gradients kept.
/// Same values as the composition up to rounding.
template <class T>
Var<T> batch_norm_relu(const Var<T>& x, const Var<T>& weight, const Var<T>& bias, Tensor<T>& running_mean,
                       Tensor<T>& running_var, BatchNormOptions o = {},
                       const std::type_identity_t<Var<T>>* residual = nullptr) {
  return detail::bn_op<true, T>("batch_norm_relu", x, weight, bias, running_mean, running_var, o, residual);
}

}  // namespace mssplace::ops
