#pragma once
// Winograd F(2x2, 3x3) for 3x3 stride-1 conv2d (any padding), forward and both
// backward products. With B^T, G, A^T the F(2,3) matrices
//   B^T = [1 0 -1 0; 0 1 1 0; 0 -1 1 0; 0 1 0 -1],  G = [1 0 0; .5 .5 .5; .5 -.5 .5; 0 0 1],
//   A^T = [1 1 1 0; 0 1 -1 -1],
// a 2x2 output tile t of channel o, read from the 4x4 input patch d_t[c] at
// rows/cols (2ty - p, 2tx - p) .. +3 (zero outside the image), is
//   y_t[o] = A^T ( sum_c U[o,c] (.) V_t[c] ) A,   U = G g G^T,  V_t = B^T d_t B,
// i.e. for each of the 16 positions xi of the 4x4 transformed tile one GEMM
//   M[xi] (Cout x T) = U[xi] (Cout x Cin) V[xi] (Cin x T):  16 multiplies per
// tile and channel pair instead of 36 (2.25x fewer).
//
// Backward by the transposition principle (every map above is linear, so each
// adjoint is the transposed map applied in reverse order). With dY_t the 2x2
// output-gradient tile and Mdy_t = A dY_t A^T (4x4, the adjoint of y = A^T M A):
//   dU[xi] = sum_t Mdy_t[xi] V_t[xi]^T  -> GEMM Mdy[xi] (Cout x T) V[xi]^T (T x Cin)
//   dg     = G^T dU G                    (adjoint of U = G g G^T)
//   dV[xi] = U[xi]^T Mdy[xi]             -> GEMM (Cin x Cout)(Cout x T)
//   dd_t   = B dV_t B^T, added into dx at the patch (patches overlap by 2).
// Mdy is shared by both gradients; dV reuses V's buffer once dU is done.
//
// Tiles are indexed by flattened tile rows r = n * tiles_y + ty; a block of
// rows [r0, r1) holds T = (r1 - r0) * tiles_x tiles, so small images from
// several batch items share one block and the GEMMs stay wide.
// Within a tile row the transforms work on even/odd (deinterleaved) columns,
// so every inner loop is contiguous and vectorises.
#include <algorithm>
#include <vector>

#include "mssplace/core/parallel.hpp"
#include "mssplace/core/tensor.hpp"
#include "mssplace/ops/gemm.hpp"

namespace mssplace::ops::detail::winograd {

struct Geom {
  index_t N, C, H, W, O, pad, Ho, Wo;  // C input channels, O output channels
  index_t ty() const { return (Ho + 1) / 2; }
  index_t tx() const { return (Wo + 1) / 2; }
  index_t rows() const { return N * ty(); }  // flattened tile rows
};

template <class T>
std::vector<T>& scratch(std::size_t n) {  // per-thread row buffers
  thread_local std::vector<T> s;
  if (s.size() < n) s.resize(n);
  return s;
}

/// row[q] = src[q - pad] for q in [0, n) (0 outside [0, W)): one padded image row.
template <class T>
void padded_row(const T* src, index_t W, index_t pad, index_t n, T* row) {
  const index_t q0 = std::clamp<index_t>(pad, 0, n), q1 = std::clamp<index_t>(W + pad, q0, n);
  std::fill(row, row + q0, T(0));
  std::copy(src + (q0 - pad), src + (q1 - pad), row + q0);
  std::fill(row + q1, row + n, T(0));
}

// 1-D kernels over n lanes, one vectorisable loop each (gcc vectorises these
// small restrict-pointer functions reliably, not the same loops inlined in the
// transforms). S is the input stride (2: every other column of a padded row).
template <int S, class T>  // B^T: (a - c, b + c, c - b, b - d)
void bt4(const T* __restrict a, const T* __restrict b, const T* __restrict c, const T* __restrict d, index_t n,
         T* __restrict v0, T* __restrict v1, T* __restrict v2, T* __restrict v3) {
  for (index_t j = 0; j < n; ++j) {
    const T a0 = a[S * j], b0 = b[S * j], c0 = c[S * j], d0 = d[S * j];
    v0[j] = a0 - c0, v1[j] = b0 + c0, v2[j] = c0 - b0, v3[j] = b0 - d0;
  }
}
template <class T>  // G: (a, (a + b + c) / 2, (a - b + c) / 2, c)
void g3(const T* __restrict a, const T* __restrict b, const T* __restrict c, index_t n, T* __restrict v0,
        T* __restrict v1, T* __restrict v2, T* __restrict v3) {
  for (index_t j = 0; j < n; ++j)
    v0[j] = a[j], v1[j] = T(0.5) * (a[j] + b[j] + c[j]), v2[j] = T(0.5) * (a[j] - b[j] + c[j]), v3[j] = c[j];
}
template <class T>  // adjoint of B^T: (g0, g1 - g2 + g3, g1 + g2 - g0, -g3)
void bt4_adj(const T* __restrict g0, const T* __restrict g1, const T* __restrict g2, const T* __restrict g3,
             index_t n, T* __restrict v0, T* __restrict v1, T* __restrict v2, T* __restrict v3) {
  for (index_t j = 0; j < n; ++j) {
    v0[j] = g0[j], v1[j] = g1[j] - g2[j] + g3[j], v2[j] = g1[j] + g2[j] - g0[j], v3[j] = -g3[j];
  }
}
template <class T>  // A^T: (m0 + m1 + m2 + b, m1 - m2 - m3 + b)
void at4(const T* __restrict m0, const T* __restrict m1, const T* __restrict m2, const T* __restrict m3, T b,
         index_t n, T* __restrict s0, T* __restrict s1) {
  for (index_t j = 0; j < n; ++j) s0[j] = m0[j] + m1[j] + m2[j] + b, s1[j] = m1[j] - m2[j] - m3[j] + b;
}
template <class T>  // A: (a, a + b, a - b, -b)
void a4(const T* __restrict a, const T* __restrict b, index_t n, T* __restrict p0, T* __restrict p1,
        T* __restrict p2, T* __restrict p3) {
  for (index_t j = 0; j < n; ++j) p0[j] = a[j], p1[j] = a[j] + b[j], p2[j] = a[j] - b[j], p3[j] = -b[j];
}
template <class T>  // dst[j] = src[2j]
void take_even(const T* __restrict src, index_t n, T* __restrict dst) {
  for (index_t j = 0; j < n; ++j) dst[j] = src[2 * j];
}
template <class T>  // dst[2j] (+)= e[j], dst[2j + 1] (+)= o[j]
void interleave(const T* __restrict e, const T* __restrict o, index_t n, bool add, T* __restrict dst) {
  if (add)
    for (index_t j = 0; j < n; ++j) dst[2 * j] += e[j], dst[2 * j + 1] += o[j];
  else
    for (index_t j = 0; j < n; ++j) dst[2 * j] = e[j], dst[2 * j + 1] = o[j];
}

/// U[xi][o][c] = (G g G^T)[xi] for w[O][C][3][3].
template <class T>
void weight_transform(const T* w, index_t O, index_t C, T* U) {
  const index_t OC = O * C;
  parallel_for(0, O, [&](index_t o) {  // per output channel: the C filters of row o, lanes over c
    T* buf = scratch<T>(static_cast<std::size_t>(21 * C)).data();
    T* gt[9];  // gt[a*3+b][c] = w[o][c][a][b]
    T* r[12];  // r[i*3+b] = (G g)[i][b]
    for (int q = 0; q < 9; ++q) gt[q] = buf + q * C;
    for (int q = 0; q < 12; ++q) r[q] = buf + (9 + q) * C;
    const T* wo = w + o * C * 9;
    for (index_t c = 0; c < C; ++c)
      for (int q = 0; q < 9; ++q) gt[q][c] = wo[c * 9 + q];
    for (int b = 0; b < 3; ++b) g3(gt[b], gt[3 + b], gt[6 + b], C, r[b], r[3 + b], r[6 + b], r[9 + b]);
    for (int i = 0; i < 4; ++i) {
      T* u = U + (4 * i) * OC + o * C;
      g3(r[3 * i], r[3 * i + 1], r[3 * i + 2], C, u, u + OC, u + 2 * OC, u + 3 * OC);
    }
  });
}

/// dw[o][c] += G^T dU G. Columns of G: a=0 (1,.5,.5,0), a=1 (0,.5,-.5,0), a=2 (0,.5,.5,1).
template <class T>
void weight_transform_adjoint(const T* dU, index_t O, index_t C, T* dw) {
  const index_t OC = O * C;
  for (index_t oc = 0; oc < OC; ++oc) {
    T q[4][3];  // dU G, per row i
    for (int i = 0; i < 4; ++i) {
      const T u0 = dU[(4 * i) * OC + oc], u1 = dU[(4 * i + 1) * OC + oc], u2 = dU[(4 * i + 2) * OC + oc],
              u3 = dU[(4 * i + 3) * OC + oc];
      q[i][0] = u0 + T(0.5) * (u1 + u2);
      q[i][1] = T(0.5) * (u1 - u2);
      q[i][2] = T(0.5) * (u1 + u2) + u3;
    }
    T* g = dw + oc * 9;
    for (int b = 0; b < 3; ++b) {
      g[b] += q[0][b] + T(0.5) * (q[1][b] + q[2][b]);
      g[3 + b] += T(0.5) * (q[1][b] - q[2][b]);
      g[6 + b] += T(0.5) * (q[1][b] + q[2][b]) + q[3][b];
    }
  }
}

/// V[xi][c][t] = (B^T d_t[c] B)[xi] for the tiles of rows [r0, r1), channels [c0, c1);
/// ldc = channel stride of V's matrices (C), Tb = tiles per block (row stride).
template <class T>
void input_transform(const T* x, const Geom& g, index_t r0, index_t r1, index_t c0, index_t c1, T* V, index_t Tb) {
  const index_t tx = g.tx(), ty = g.ty(), L = tx + 1, HW = g.H * g.W, CT = g.C * Tb;
  parallel_for(c0, c1, [&](index_t c) {
    T* buf = scratch<T>(static_cast<std::size_t>(16 * L)).data();
    T *d[4], *e[4], *o[4];  // d[k]: padded patch row k (2L columns); e / o: B^T over rows, even / odd columns
    for (int k = 0; k < 4; ++k) d[k] = buf + 2 * k * L, e[k] = buf + (8 + 2 * k) * L, o[k] = buf + (9 + 2 * k) * L;
    for (index_t r = r0; r < r1; ++r) {
      const index_t n = r / ty, y0 = 2 * (r % ty) - g.pad;
      const T* xc = x + n * g.C * HW + c * HW;
      for (int k = 0; k < 4; ++k) {
        const index_t iy = y0 + k;
        if (iy < 0 || iy >= g.H)
          std::fill_n(d[k], 2 * L, T(0));
        else
          padded_row(xc + iy * g.W, g.W, g.pad, 2 * L, d[k]);
      }
      bt4<2>(d[0], d[1], d[2], d[3], L, e[0], e[1], e[2], e[3]);  // B^T over rows, even columns
      bt4<2>(d[0] + 1, d[1] + 1, d[2] + 1, d[3] + 1, L, o[0], o[1], o[2], o[3]);  // odd columns
      T* vt = V + c * Tb + (r - r0) * tx;
      for (int i = 0; i < 4; ++i)  // B over columns: tile j has columns e[j], o[j], e[j+1], o[j+1]
        bt4<1>(e[i], o[i], e[i] + 1, o[i] + 1, tx, vt + (4 * i) * CT, vt + (4 * i + 1) * CT,
               vt + (4 * i + 2) * CT, vt + (4 * i + 3) * CT);
    }
  });
}

/// dx += B dV_t B^T at every patch of rows [r0, r1), channels [c0, c1) (adjoint of input_transform).
/// 1-D adjoint of B^T: (g0, g1 - g2 + g3, -g0 + g1 + g2, -g3).
template <class T>
void input_transform_adjoint(const T* dV, const Geom& g, index_t r0, index_t r1, index_t c0, index_t c1, T* dx,
                             index_t Tb) {
  const index_t tx = g.tx(), ty = g.ty(), L = tx + 1, HW = g.H * g.W, CT = g.C * Tb;
  parallel_for(c0, c1, [&](index_t c) {
    T* buf = scratch<T>(static_cast<std::size_t>(26 * L)).data();
    T *E[4], *Od[4], *R[4][4], *Rw = buf + 24 * L;  // R[a][k]: rows combined (adjoint over rows), per column index k
    for (int k = 0; k < 4; ++k) E[k] = buf + 2 * k * L, Od[k] = buf + (2 * k + 1) * L;
    for (int a = 0; a < 4; ++a)
      for (int k = 0; k < 4; ++k) R[a][k] = buf + (8 + 4 * a + k) * L;
    for (index_t r = r0; r < r1; ++r) {
      const index_t n = r / ty, y0 = 2 * (r % ty) - g.pad;
      const T* dt = dV + c * Tb + (r - r0) * tx;
      for (int k = 0; k < 4; ++k)  // adjoint of B^T over rows, per column index k
        bt4_adj(dt + k * CT, dt + (4 + k) * CT, dt + (8 + k) * CT, dt + (12 + k) * CT, tx, R[0][k], R[1][k], R[2][k],
                R[3][k]);
      for (int a = 0; a < 4; ++a) {  // columns: tile j adds to E[j], O[j], E[j+1], O[j+1]
        T* __restrict Ea = E[a];
        T* __restrict Oa = Od[a];
        const T* __restrict k0 = R[a][0];
        const T* __restrict k1 = R[a][1];
        const T* __restrict k2 = R[a][2];
        const T* __restrict k3 = R[a][3];
        Ea[0] = Oa[0] = T(0);
        for (index_t j = 0; j < tx; ++j) {
          Ea[j + 1] = k2[j] + k1[j] - k0[j];
          Oa[j + 1] = -k3[j];
        }
        for (index_t j = 0; j < tx; ++j) {
          Ea[j] += k0[j];
          Oa[j] += k1[j] - k2[j] + k3[j];
        }
      }
      T* xc = dx + n * g.C * HW + c * HW;
      const index_t q0 = std::clamp<index_t>(g.pad, 0, 2 * L), q1 = std::clamp<index_t>(g.W + g.pad, q0, 2 * L);
      for (int k = 0; k < 4; ++k) {
        const index_t iy = y0 + k;
        if (iy < 0 || iy >= g.H) continue;
        interleave(E[k], Od[k], L, false, Rw);  // the padded row, then add its in-image part
        T* __restrict xr = xc + iy * g.W - g.pad;
        for (index_t q = q0; q < q1; ++q) xr[q] += Rw[q];
      }
    }
  });
}

/// y[o] (+= or =) A^T M_t[o] A (+ bias[o]) for rows [r0, r1), channels [o0, o1).
template <class T>
void output_transform(const T* M, const Geom& g, index_t r0, index_t r1, index_t o0, index_t o1, const T* bias,
                      bool accumulate, T* y, index_t Tb) {
  const index_t tx = g.tx(), ty = g.ty(), P = g.Ho * g.Wo, OT = g.O * Tb;
  parallel_for(o0, o1, [&](index_t o) {
    T* buf = scratch<T>(static_cast<std::size_t>(12 * tx + 2)).data();
    T *sr[2][4], *ye = buf + 8 * tx, *yodd = buf + 10 * tx + 1;  // sr[i][k]: A^T over rows
    for (int i = 0; i < 2; ++i)
      for (int k = 0; k < 4; ++k) sr[i][k] = buf + (4 * i + k) * tx;
    const T b = bias ? bias[o] : T(0);
    for (index_t r = r0; r < r1; ++r) {
      const index_t n = r / ty, oy = 2 * (r % ty);
      const T* mt = M + o * Tb + (r - r0) * tx;
      for (int k = 0; k < 4; ++k)
        at4(mt + k * OT, mt + (4 + k) * OT, mt + (8 + k) * OT, mt + (12 + k) * OT, T(0), tx, sr[0][k], sr[1][k]);
      T* yo = y + n * g.O * P + o * P;
      const index_t full = g.Wo / 2;
      for (int i = 0; i < 2 && oy + i < g.Ho; ++i) {
        at4(sr[i][0], sr[i][1], sr[i][2], sr[i][3], b, tx, ye, yodd);  // A over columns: even / odd outputs
        T* yr = yo + (oy + i) * g.Wo;
        interleave(ye, yodd, full, accumulate, yr);
        if (full < tx) yr[2 * full] = (accumulate ? yr[2 * full] : T(0)) + ye[full];
      }
    }
  });
}

/// Mdy[xi][o][t] = (A dY_t[o] A^T)[xi] (adjoint of output_transform); dY is zero past Ho / Wo.
/// 1-D A: (a0, a0 + a1, a0 - a1, -a1).
template <class T>
void grad_transform(const T* dy, const Geom& g, index_t r0, index_t r1, index_t o0, index_t o1, T* Mdy, index_t Tb) {
  const index_t tx = g.tx(), ty = g.ty(), P = g.Ho * g.Wo, OT = g.O * Tb;
  parallel_for(o0, o1, [&](index_t o) {
    T* buf = scratch<T>(static_cast<std::size_t>(12 * tx)).data();
    T *e[2], *od[2], *p[2][4];  // e / od: even / odd columns of the two dY rows; p[i][k]: A over columns
    for (int i = 0; i < 2; ++i) {
      e[i] = buf + 2 * i * tx, od[i] = buf + (2 * i + 1) * tx;
      for (int k = 0; k < 4; ++k) p[i][k] = buf + (4 + 4 * i + k) * tx;
    }
    const index_t full = g.Wo / 2;
    for (index_t r = r0; r < r1; ++r) {
      const index_t n = r / ty, oy = 2 * (r % ty);
      const T* yo = dy + n * g.O * P + o * P;
      const int rows = oy + 1 < g.Ho ? 2 : 1;
      for (int i = 0; i < rows; ++i) {
        const T* yr = yo + (oy + i) * g.Wo;
        take_even(yr, tx, e[i]);  // tx even columns (the last one exists even when Wo is odd)
        take_even(yr + 1, full, od[i]);
        if (full < tx) od[i][full] = T(0);
        a4(e[i], od[i], tx, p[i][0], p[i][1], p[i][2], p[i][3]);
      }
      if (rows == 1)
        for (int k = 0; k < 4; ++k) std::fill_n(p[1][k], tx, T(0));
      T* mt = Mdy + o * Tb + (r - r0) * tx;
      for (int k = 0; k < 4; ++k)  // A over rows
        a4(p[0][k], p[1][k], tx, mt + k * OT, mt + (4 + k) * OT, mt + (8 + k) * OT, mt + (12 + k) * OT);
    }
  });
}

/// Tile rows per block: V (16 x Cin x T) and M (16 x Cout x T) kept near
/// block_floats() each (L2-resident between transform and GEMM), but with at
/// least max(Cin, Cout) tiles so that streaming U[xi] (Cout x Cin) into each
/// GEMM costs no more than V[xi] (Cin x T). Measured (1 thread, fwd+bwd,
/// docs/performance.md): 64 and 128 channels prefer 2^18 floats (256 and 128
/// tiles); at 256 channels the 256-tile floor beats 64-tile blocks by ~12%.
inline index_t& block_floats() {  // tunable (tests force one tile row per block)
  static index_t v = index_t{1} << 18;
  return v;
}
inline index_t block_rows(const Geom& g) {
  const index_t cmax = std::max(g.C, g.O), tx = std::max<index_t>(1, g.tx());
  const index_t by_cache = block_floats() / std::max<index_t>(1, 16 * cmax * tx);
  const index_t by_weights = block_floats() > 16 * cmax * tx ? (cmax + tx - 1) / tx : 1;  // tests: 1 row
  return std::clamp<index_t>(std::max(by_cache, by_weights), 1, g.rows());
}

/// y = conv3x3_s1(x, w) (+ bias) over images [n0, n1); U = weight_transform(w).
/// GEMMs and transforms use the pool when called outside a parallel region.
template <class T>
void forward(const T* x, const T* U, const T* bias, const Geom& g, index_t n0, index_t n1, T* y) {
  const index_t rb = block_rows(g), Tb = rb * g.tx();
  // Tensor storage comes from the caching pool: no page faults on every call.
  Tensor<T> Vt = Tensor<T>::empty(Shape{16 * g.C * Tb}), Mt = Tensor<T>::empty(Shape{16 * g.O * Tb});
  T *V = Vt.data(), *M = Mt.data();
  for (index_t r0 = n0 * g.ty(); r0 < n1 * g.ty(); r0 += rb) {
    const index_t r1 = std::min(n1 * g.ty(), r0 + rb), T1 = (r1 - r0) * g.tx();
    input_transform(x, g, r0, r1, 0, g.C, V, Tb);
    for (int xi = 0; xi < 16; ++xi)
      gemm<T>(false, false, g.O, T1, g.C, T(1), U + xi * g.O * g.C, g.C, V + xi * g.C * Tb, Tb, T(0),
              M + xi * g.O * Tb, Tb);
    output_transform(M, g, r0, r1, 0, g.O, bias, false, y, Tb);
  }
}

/// Backward over images [n0, n1): dU += sum_t Mdy V^T (when dU), dx += adjoint (when dx).
template <class T>
void backward(const T* x, const T* dy, const T* U, const Geom& g, index_t n0, index_t n1, T* dU, T* dx) {
  const index_t rb = block_rows(g), Tb = rb * g.tx();
  // Tensor storage comes from the caching pool: no page faults on every call.
  Tensor<T> Vt = Tensor<T>::empty(Shape{16 * g.C * Tb}), Mt = Tensor<T>::empty(Shape{16 * g.O * Tb});
  T *V = Vt.data(), *M = Mt.data();
  for (index_t r0 = n0 * g.ty(); r0 < n1 * g.ty(); r0 += rb) {
    const index_t r1 = std::min(n1 * g.ty(), r0 + rb), T1 = (r1 - r0) * g.tx();
    grad_transform(dy, g, r0, r1, 0, g.O, M, Tb);
    if (dU) {
      input_transform(x, g, r0, r1, 0, g.C, V, Tb);
      for (int xi = 0; xi < 16; ++xi)
        gemm<T>(false, true, g.O, g.C, T1, T(1), M + xi * g.O * Tb, Tb, V + xi * g.C * Tb, Tb, T(1),
                dU + xi * g.O * g.C, g.C);
    }
    if (dx) {
      for (int xi = 0; xi < 16; ++xi)
        gemm<T>(true, false, g.C, T1, g.O, T(1), U + xi * g.O * g.C, g.C, M + xi * g.O * Tb, Tb, T(0),
                V + xi * g.C * Tb, Tb);
      input_transform_adjoint(V, g, r0, r1, 0, g.C, dx, Tb);
    }
  }
}

}  // namespace mssplace::ops::detail::winograd
