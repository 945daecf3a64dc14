#pragma once
// Winograd F(m x m, 3 x 3) for 3x3 stride-1 conv2d (any padding), forward and
// both backward products, for output tiles m = 2 (4x4 input patches) and m = 4
// (6x6 patches). With alpha = m + 2 and the F(m, 3) matrices B^T (alpha x alpha),
// G (alpha x 3), A^T (m x alpha) of Lavin & Gray (Tiles<m> below), an m x m output
// tile t of channel o, read from the alpha x alpha input patch d_t[c] at
// rows/cols (m ty - p, m tx - p) .. + alpha - 1 (zero outside the image), is
//   y_t[o] = A^T ( sum_c U[o,c] (.) V_t[c] ) A,   U = G g G^T,  V_t = B^T d_t B,
// i.e. for each of the alpha^2 positions xi of the transformed tile one GEMM
//   M[xi] (Cout x T) = U[xi] (Cout x Cin) V[xi] (Cin x T):  alpha^2 multiplies per
// m^2 outputs and channel pair instead of 9 m^2 (2.25x fewer for m = 2, 4x for m = 4).
//
// Backward by the transposition principle (every map above is linear, so each
// adjoint is the transposed map applied in reverse order). With dY_t the m x m
// output-gradient tile and Mdy_t = A dY_t A^T (alpha x alpha, the adjoint of y = A^T M A):
//   dU[xi] = sum_t Mdy_t[xi] V_t[xi]^T  -> GEMM Mdy[xi] (Cout x T) V[xi]^T (T x Cin)
//   dg     = G^T dU G                    (adjoint of U = G g G^T)
//   dV[xi] = U[xi]^T Mdy[xi]             -> GEMM (Cin x Cout)(Cout x T)
//   dd_t   = B dV_t B^T, added into dx at the patch (patches overlap by 2).
// Mdy is shared by both gradients; dV reuses V's buffer once dU is done.
//
// Tiles are indexed by flattened tile rows r = n * tiles_y + ty; a block of
// rows [r0, r1) holds T = (r1 - r0) * tiles_x tiles, so small images from
// several batch items share one block and the GEMMs stay wide. Every 1-D
// transform is one call of `lanes`: a constant matrix applied across the tiles
// of a row, 16 tiles at a time through local arrays (vectorised by gcc). The float
// U[xi] are packed for the GEMM kernel once per call, not once per tile block.
#include <algorithm>
#include <type_traits>
#include <vector>

#include "mssplace/core/dispatch.hpp"
#include "mssplace/core/parallel.hpp"
#include "mssplace/core/scratch.hpp"
#include "mssplace/core/tensor.hpp"
#include "mssplace/kernels/gemm.hpp"
#include "mssplace/kernels/strided.hpp"

namespace mssplace::kernels::winograd {

/// The F(m, 3) matrices (double, so the double path is exact to rounding).
template <int m>
struct Tiles;
template <>
struct Tiles<2> {
  static constexpr double BT[4][4] = {{1, 0, -1, 0}, {0, 1, 1, 0}, {0, -1, 1, 0}, {0, 1, 0, -1}};
  static constexpr double G[4][3] = {{1, 0, 0}, {.5, .5, .5}, {.5, -.5, .5}, {0, 0, 1}};
  static constexpr double AT[2][4] = {{1, 1, 1, 0}, {0, 1, -1, -1}};
};
template <>
struct Tiles<4> {
  static constexpr double BT[6][6] = {{4, 0, -5, 0, 1, 0},  {0, -4, -4, 1, 1, 0}, {0, 4, -4, -1, 1, 0},
                                      {0, -2, -1, 2, 1, 0}, {0, 2, -1, -2, 1, 0}, {0, 4, 0, -5, 0, 1}};
  static constexpr double G[6][3] = {{1. / 4, 0, 0},          {-1. / 6, -1. / 6, -1. / 6}, {-1. / 6, 1. / 6, -1. / 6},
                                     {1. / 24, 1. / 12, 1. / 6}, {1. / 24, -1. / 12, 1. / 6}, {0, 0, 1}};
  static constexpr double AT[4][6] = {{1, 1, 1, 1, 1, 0}, {0, 1, -1, 2, -2, 0}, {0, 1, 1, 4, 4, 0}, {0, 1, -1, 8, -8, 1}};
};

struct Geom {
  index_t N, C, H, W, O, pad, Ho, Wo;  // C input channels, O output channels
  index_t m = 2;                       // output tile (2 or 4)
  index_t alpha() const { return m + 2; }
  index_t a2() const { return alpha() * alpha(); }
  index_t ty() const { return (Ho + m - 1) / m; }
  index_t tx() const { return (Wo + m - 1) / m; }
  index_t rows() const { return N * ty(); }  // flattened tile rows
};

/// Lanes per block of `lanes`; rows it reads and writes are padded to a multiple.
constexpr index_t kLanes = 16;
inline index_t round_lanes(index_t n) { return (n + kLanes - 1) / kLanes * kLanes; }

/// out[r][j] = sum_k Mat[r][k] in[k][j] for j in [0, n) (Tr: Mat transposed). Mat is a
/// constant, so after unrolling the zero terms vanish and +-1 costs no multiply. Lanes go
/// 16 at a time through local arrays: loads first, then stores, so outputs may alias nothing.
/// Unless Exact, the last block runs full width: it reads in[k] and writes out[r] up to
/// round_lanes(n) - 1, so callers leave that much room (the extra lanes hold garbage that
/// is overwritten later or never read); no slow tail path. Strided inputs are gathered
/// into unit-stride phases first (kernels/strided.hpp).
template <auto& Mat, bool Tr, bool Exact = false, class T>
void lanes(const T* const* in, index_t n, T* const* out) {
  using M = std::remove_cvref_t<decltype(Mat)>;
  constexpr int R = Tr ? int(std::extent_v<M, 1>) : int(std::extent_v<M, 0>);
  constexpr int K = Tr ? int(std::extent_v<M, 0>) : int(std::extent_v<M, 1>);
  constexpr index_t L = kLanes;
  auto block = [&](index_t j, auto full, index_t cnt) {  // full: a compile-time cnt == L
    T x[K][L], y[R][L];
    if constexpr (decltype(full)::value) {
#pragma GCC unroll 8
      for (int k = 0; k < K; ++k)
        for (index_t l = 0; l < L; ++l) x[k][l] = in[k][j + l];
    } else {
      for (int k = 0; k < K; ++k)
        for (index_t l = 0; l < L; ++l) x[k][l] = l < cnt ? in[k][j + l] : T(0);
    }
#pragma GCC unroll 8
    for (int r = 0; r < R; ++r) {
      for (index_t l = 0; l < L; ++l) y[r][l] = T(0);
#pragma GCC unroll 8
      for (int k = 0; k < K; ++k) {
        const double c = Tr ? Mat[k][r] : Mat[r][k];
        if (c != 0)
          for (index_t l = 0; l < L; ++l) y[r][l] += T(c) * x[k][l];
      }
    }
#pragma GCC unroll 8
    for (int r = 0; r < R; ++r) {
      if constexpr (decltype(full)::value)
        for (index_t l = 0; l < L; ++l) out[r][j + l] = y[r][l];
      else
        for (index_t l = 0; l < cnt; ++l) out[r][j + l] = y[r][l];
    }
  };
  index_t j = 0;
  for (; j + L <= n || (!Exact && j < n); j += L) block(j, std::true_type{}, L);
  if (j < n) block(j, std::false_type{}, n - j);
}

/// U[xi][o][c] = (G g G^T)[xi] for w[O][C][3][3].
template <int m, class T>
void weight_transform(const T* w, index_t O, index_t C, T* U) {
  constexpr int a = m + 2;
  const index_t OC = O * C;
  parallel_for_isa(0, O, [&](index_t o) {  // per output channel: the C filters of row o, lanes over c
    T* buf = thread_scratch<T>(static_cast<std::size_t>((9 + 3 * a) * C));
    T* gt[9];      // gt[i*3+b][c] = w[o][c][i][b]
    T* r[3 * a];   // r[i*3+b] = (G g)[i][b]
    for (int q = 0; q < 9; ++q) gt[q] = buf + q * C;
    for (int q = 0; q < 3 * a; ++q) r[q] = buf + (9 + q) * C;
    const T* wo = w + o * C * 9;
    for (index_t c = 0; c < C; ++c)
      for (int q = 0; q < 9; ++q) gt[q][c] = wo[c * 9 + q];
    for (int b = 0; b < 3; ++b) {  // G over the kernel's rows, per kernel column b
      const T* in[3] = {gt[b], gt[3 + b], gt[6 + b]};
      T* out[a];
      for (int i = 0; i < a; ++i) out[i] = r[3 * i + b];
      lanes<Tiles<m>::G, false, true>(in, C, out);
    }
    for (int i = 0; i < a; ++i) {  // G over the columns
      const T* in[3] = {r[3 * i], r[3 * i + 1], r[3 * i + 2]};
      T* out[a];
      for (int j = 0; j < a; ++j) out[j] = U + (a * i + j) * OC + o * C;  // other threads write o +- 1
      lanes<Tiles<m>::G, false, true>(in, C, out);
    }
  });
}

/// dw[o][c] += G^T dU G (adjoint of weight_transform), lanes over blocks of (o, c) pairs.
template <int m, class T>
void weight_transform_adjoint(const T* dU, index_t O, index_t C, T* dw) {
  constexpr int a = m + 2;
  constexpr index_t B = 256;  // (o, c) pairs per task
  const index_t OC = O * C;
  parallel_for_isa(0, (OC + B - 1) / B, [&](index_t blk) {
    const index_t p0 = blk * B, n = std::min(B, OC - p0);
    T* buf = thread_scratch<T>(static_cast<std::size_t>((3 * a + 9) * B));
    T *q[a][3], *t[9];  // q[i][b] = (dU G)[i][b]; t[r*3+b] = (G^T dU G)[r][b]
    for (int i = 0; i < a; ++i)
      for (int b = 0; b < 3; ++b) q[i][b] = buf + (3 * i + b) * B;
    for (int k = 0; k < 9; ++k) t[k] = buf + (3 * a + k) * B;
    for (int i = 0; i < a; ++i) {  // G^T over columns j, per row i
      const T* in[a];
      for (int j = 0; j < a; ++j) in[j] = dU + (a * i + j) * OC + p0;
      lanes<Tiles<m>::G, true, true>(in, n, q[i]);
    }
    for (int b = 0; b < 3; ++b) {  // G^T over rows i
      const T* in[a];
      T* out[3] = {t[b], t[3 + b], t[6 + b]};
      for (int i = 0; i < a; ++i) in[i] = q[i][b];
      lanes<Tiles<m>::G, true, true>(in, n, out);
    }
    for (index_t l = 0; l < n; ++l)
      for (int k = 0; k < 9; ++k) dw[(p0 + l) * 9 + k] += t[k][l];
  });
}

/// V[xi][c][t] = (B^T d_t[c] B)[xi] for the tiles of rows [r0, r1), channels [c0, c1);
/// Tb = row stride of V's matrices (block_ld: at least the block's tiles + kLanes; C * Tb per xi).
template <int m, class T>
void input_transform(const T* x, const Geom& g, index_t r0, index_t r1, index_t c0, index_t c1, T* V, index_t Tb) {
  constexpr int a = m + 2;
  const index_t tx = g.tx(), ty = g.ty(), HW = g.H * g.W, CT = g.C * Tb;
  const index_t Pw = round_lanes(m * round_lanes(tx) + a);  // row pitch: room for the phase gathers
  const index_t tr = round_lanes(tx), W = g.W, pad = g.pad;
  const int vl = strided::block_lanes();
  parallel_for_isa(c0, c1, [&](index_t c) {
    T* buf = thread_scratch<T>(static_cast<std::size_t>(a * Pw + a * tr + W));
    T *R[a], *P[a], *Rx[a];  // R[i]: B^T over the patch rows, padded; Rx[i]: its image columns; P: R[i]'s phases
    const T* d[a];           // the patch rows: image rows in place, or a row of zeros above / below the image
    T* zeros = buf + a * Pw + a * tr;
    std::fill_n(zeros, W, T(0));
    for (int k = 0; k < a; ++k) {
      R[k] = buf + k * Pw, P[k] = buf + a * Pw + k * tr, Rx[k] = R[k] + pad;
      std::fill_n(R[k], pad, T(0));                  // the padding columns of B^T d are 0:
      std::fill(R[k] + pad + W, R[k] + Pw, T(0));  // d is 0 there
    }
    for (index_t r = r0; r < r1; ++r) {
      const index_t n = r / ty, y0 = m * (r % ty) - pad;
      const T* xc = x + n * g.C * HW + c * HW;
      for (int k = 0; k < a; ++k) {
        const index_t iy = y0 + k;
        d[k] = iy < 0 || iy >= g.H ? zeros : xc + iy * W;
      }
      lanes<Tiles<m>::BT, false, true>(d, W, Rx);  // exact: reads no column past the image row
      T* vt = V + c * Tb + (r - r0) * tx;
      for (int i = 0; i < a; ++i) {  // B over columns: tile j reads columns m j .. m j + a - 1
        T* out[a];
        for (int k = 0; k < a; ++k) out[k] = vt + (a * i + k) * CT;
        strided::gather_phases<m, a>(R[i], Pw, tx, P, tr, vl);  // the phases P[k][j] = R[i][m j + k]
        lanes<Tiles<m>::BT, false>(P, tx, out);
      }
    }
  });
}

/// dx += B dV_t B^T at every patch of rows [r0, r1), channels [c0, c1) (adjoint of input_transform).
/// assign: dx holds no values yet and the calls cover its images' tile rows in order, so an image
/// row the tile row above did not reach (patch rows p >= 2, or every row of tile row 0) is
/// stored instead of added: no zero-fill pass over dx and no read of it on first touch.
template <int m, class T>
void input_transform_adjoint(const T* dV, const Geom& g, index_t r0, index_t r1, index_t c0, index_t c1, T* dx,
                             index_t Tb, bool assign = false) {
  constexpr int a = m + 2;
  const index_t tx = g.tx(), ty = g.ty(), Wp = m * tx + 2, HW = g.H * g.W, CT = g.C * Tb, tr = round_lanes(tx);
  const int vl = strided::block_lanes();
  parallel_for_isa(c0, c1, [&](index_t c) {
    T* buf = thread_scratch<T>(static_cast<std::size_t>((a * a + a) * tr + Wp));
    T *Rr[a][a], *E[a], *Rw = buf + (a * a + a) * tr;  // Rr[p][k]: rows combined, per column index k
    for (int p = 0; p < a; ++p) {
      E[p] = buf + (a * a + p) * tr;
      for (int k = 0; k < a; ++k) Rr[p][k] = buf + (a * p + k) * tr;
    }
    for (index_t r = r0; r < r1; ++r) {
      const index_t n = r / ty, y0 = m * (r % ty) - g.pad;
      const T* dt = dV + c * Tb + (r - r0) * tx;
      for (int k = 0; k < a; ++k) {  // adjoint of B^T over rows, per column index k
        const T* in[a];
        T* out[a];
        for (int i = 0; i < a; ++i) in[i] = dt + (a * i + k) * CT, out[i] = Rr[i][k];
        lanes<Tiles<m>::BT, true>(in, tx, out);
      }
      T* xc = dx + n * g.C * HW + c * HW;
      const index_t q0 = std::clamp<index_t>(g.pad, 0, Wp), q1 = std::clamp<index_t>(g.W + g.pad, q0, Wp);
      for (int p = 0; p < a; ++p) {  // patch row p: adjoint over columns, then scatter-add
        const index_t iy = y0 + p;
        if (iy < 0 || iy >= g.H) continue;
        lanes<Tiles<m>::BT, true>(Rr[p], tx, E);
        strided::overlap_add<m, a>(E, tx, Rw, Wp, vl);  // the padded row; tile j adds E[b][j] at column m j + b
        T* __restrict xr = xc + iy * g.W - g.pad;
        if (assign && (p >= 2 || r % ty == 0))  // the patch above ends at its row m + 1 = our row 1
          std::copy(Rw + q0, Rw + q1, xr + q0);
        else
          for (index_t q = q0; q < q1; ++q) xr[q] += Rw[q];
      }
    }
  });
}

/// y[o] (+= or =) A^T M_t[o] A (+ bias[o]) for rows [r0, r1), channels [o0, o1).
template <int m, class T>
void output_transform(const T* M, const Geom& g, index_t r0, index_t r1, index_t o0, index_t o1, const T* bias,
                      bool accumulate, T* y, index_t Tb) {
  constexpr int a = m + 2;
  const index_t tx = g.tx(), ty = g.ty(), P = g.Ho * g.Wo, OT = g.O * Tb, tr = round_lanes(tx);
  const int vl = strided::block_lanes();
  parallel_for_isa(o0, o1, [&](index_t o) {
    T* buf = thread_scratch<T>(static_cast<std::size_t>((m * a + m) * tr));
    T *S[m][a], *Y[m];  // S[i][k]: A^T over rows; Y[l]: output column l of each tile
    for (int i = 0; i < m; ++i) {
      Y[i] = buf + (m * a + i) * tr;
      for (int k = 0; k < a; ++k) S[i][k] = buf + (a * i + k) * tr;
    }
    const T b = bias ? bias[o] : T(0);
    for (index_t r = r0; r < r1; ++r) {
      const index_t n = r / ty, oy = m * (r % ty);
      const T* mt = M + o * Tb + (r - r0) * tx;
      for (int k = 0; k < a; ++k) {
        const T* in[a];
        T* out[m];
        for (int q = 0; q < a; ++q) in[q] = mt + (a * q + k) * OT;
        for (int i = 0; i < m; ++i) out[i] = S[i][k];
        lanes<Tiles<m>::AT, false>(in, tx, out);
      }
      T* yo = y + n * g.O * P + o * P;
      for (int i = 0; i < m && oy + i < g.Ho; ++i) {
        lanes<Tiles<m>::AT, false>(S[i], tx, Y);  // A over columns
        T* yr = yo + (oy + i) * g.Wo;  // yr[m j + l] = Y[l][j] + b inside the image
        if (accumulate)
          strided::scatter_phases<m, true>(Y, tx, b, yr, g.Wo, vl);
        else
          strided::scatter_phases<m, false>(Y, tx, b, yr, g.Wo, vl);
      }
    }
  });
}

/// Mdy[xi][o][t] = (A dY_t[o] A^T)[xi] (adjoint of output_transform); dY is zero past Ho / Wo.
template <int m, class T>
void grad_transform(const T* dy, const Geom& g, index_t r0, index_t r1, index_t o0, index_t o1, T* Mdy, index_t Tb) {
  constexpr int a = m + 2;
  const index_t tx = g.tx(), ty = g.ty(), P = g.Ho * g.Wo, OT = g.O * Tb, tr = round_lanes(tx);
  const index_t inside = g.Wo / m;  // tiles whose m columns are all inside the image
  const int vl = strided::block_lanes();
  parallel_for_isa(o0, o1, [&](index_t o) {
    T* buf = thread_scratch<T>(static_cast<std::size_t>((m + m * a) * tr));
    T *Ph[m], *Q[m][a];  // Ph[l]: column l of each tile of one dY row; Q[i][k]: A over columns
    for (int l = 0; l < m; ++l) {
      Ph[l] = buf + l * tr;
      for (int k = 0; k < a; ++k) Q[l][k] = buf + (m + a * l + k) * tr;
    }
    for (index_t r = r0; r < r1; ++r) {
      const index_t n = r / ty, oy = m * (r % ty);
      const T* yo = dy + n * g.O * P + o * P;
      for (int i = 0; i < m; ++i) {
        if (oy + i >= g.Ho) {
          for (int k = 0; k < a; ++k) std::fill_n(Q[i][k], tx, T(0));
          continue;
        }
        const T* yr = yo + (oy + i) * g.Wo;
        strided::gather_phases<m, m>(yr, g.Wo, inside, Ph, tr, vl);  // Ph[l][j] = yr[m j + l]
        for (index_t j = inside; j < tx; ++j)                   // the last tile, cut by the edge: 0 outside
          for (int l = 0; l < m; ++l) Ph[l][j] = m * j + l < g.Wo ? yr[m * j + l] : T(0);
        lanes<Tiles<m>::AT, true>(Ph, tx, Q[i]);
      }
      T* mt = Mdy + o * Tb + (r - r0) * tx;
      for (int k = 0; k < a; ++k) {  // A over rows
        const T* in[m];
        T* out[a];
        for (int i = 0; i < m; ++i) in[i] = Q[i][k];
        for (int q = 0; q < a; ++q) out[q] = mt + (a * q + k) * OT;
        lanes<Tiles<m>::AT, true>(in, tx, out);
      }
    }
  });
}

/// Output tile size: m = 4 (4x fewer multiplies than direct) once the output has
/// at least 8 rows and columns, else m = 2 (less padding waste on tiny maps).
/// winograd_tile() = 2 or 4 forces one (tests, benchmarks); 0 is automatic.
inline index_t& winograd_tile() {
  static index_t v = 0;
  return v;
}
inline index_t tile_for(index_t Ho, index_t Wo) {
  if (winograd_tile() == 2 || winograd_tile() == 4) return winograd_tile();
  return std::min(Ho, Wo) >= 8 ? 4 : 2;
}

/// Tile rows per block: V (alpha^2 x Cin x T) and M (alpha^2 x Cout x T) kept near
/// block_floats() each (L2-resident between transform and GEMM), but with at
/// least max(Cin, Cout) tiles so that streaming U[xi] (Cout x Cin) into each
/// GEMM costs no more than V[xi] (Cin x T). Measured for m = 2 (1 thread, fwd+bwd,
/// docs/performance.md): 64 and 128 channels prefer 2^18 floats (256 and 128
/// tiles); at 256 channels the 256-tile floor beats 64-tile blocks by ~12%.
inline index_t& block_floats() {  // tunable (tests force one tile row per block)
  static index_t v = index_t{1} << 18;
  return v;
}
inline index_t block_rows(const Geom& g) {
  const index_t cmax = std::max(g.C, g.O), tx = std::max<index_t>(1, g.tx()), per_row = g.a2() * cmax * tx;
  const index_t by_cache = block_floats() / std::max<index_t>(1, per_row);
  const index_t by_weights = block_floats() > per_row ? (cmax + tx - 1) / tx : 1;  // tests: 1 row
  return std::clamp<index_t>(std::max(by_cache, by_weights), 1, g.rows());
}

/// Row stride of the V / M matrices of a block of Tb tiles: the transforms' full-width
/// lanes may run up to kLanes - 1 tiles past a block's last tile (see lanes), and an odd
/// number of 64-byte lines, so the GEMMs read V and M in place (kernels/sgemm_blocked.hpp).
inline index_t block_ld(index_t Tb) {
  const index_t ld = round_lanes(Tb) + kLanes;
  return ld % 32 == 0 ? ld + 16 : ld;
}

/// Runs f(r0, r1, T1, V, M, ld) over the tile blocks of images [n0, n1): rows [r0, r1)
/// holding T1 tiles, with block buffers V (alpha^2 x C x ld) and M (alpha^2 x O x ld).
template <class T, class F>
void for_tile_blocks(const Geom& g, index_t n0, index_t n1, F&& f) {
  const index_t rb = block_rows(g), ld = block_ld(rb * g.tx());
  // Tensor storage comes from the caching pool: no page faults on every call.
  Tensor<T> V = Tensor<T>::empty(Shape{g.a2() * g.C * ld}), M = Tensor<T>::empty(Shape{g.a2() * g.O * ld});
  for (index_t r0 = n0 * g.ty(); r0 < n1 * g.ty(); r0 += rb) {
    const index_t r1 = std::min(n1 * g.ty(), r0 + rb);
    f(r0, r1, (r1 - r0) * g.tx(), V.data(), M.data(), ld);
  }
}

/// The alpha^2 matrices U[xi] (O x C, or their transposes) as GEMM left operands, packed
/// once per call for float (kernels::pack_a) instead of once per tile block; for double,
/// plain pointers into U.
template <class T>
struct WeightOperands {
  const T* U;
  index_t O, C;
  bool ta;
  std::vector<PackedA> packed;
  WeightOperands(const T* u, const Geom& g, bool transposed, bool several_blocks)
      : U(u), O(g.O), C(g.C), ta(transposed) {
    if constexpr (std::is_same_v<T, float>) {
      if (!several_blocks) return;  // one tile block: each U[xi] is packed once by gemm anyway
      packed.reserve(static_cast<std::size_t>(g.a2()));
      for (index_t xi = 0; xi < g.a2(); ++xi)
        packed.push_back(pack_a<float>(ta, ta ? C : O, ta ? O : C, U + xi * O * C, C));
    }
  }
  /// out[xi] (rows x T1) = op(U[xi]) in[xi] (T1 columns, row stride ld).
  void multiply(index_t xi, index_t T1, const T* in, index_t ld, T* out) const {
    if constexpr (std::is_same_v<T, float>) {
      if (!packed.empty())
        return gemm_packed<float>(packed[static_cast<std::size_t>(xi)], false, T1, 1.0f, in, ld, 0.0f, out, ld);
    }
    gemm<T>(ta, false, ta ? C : O, T1, ta ? O : C, T(1), U + xi * O * C, C, in, ld, T(0), out, ld);
  }
};

/// True when for_tile_blocks(g, n0, n1) runs more than one block.
inline bool several_blocks(const Geom& g, index_t n0, index_t n1) { return (n1 - n0) * g.ty() > block_rows(g); }

template <int m, class T>
void forward_m(const T* x, const T* U, const T* bias, const Geom& g, index_t n0, index_t n1, T* y) {
  const WeightOperands<T> u(U, g, false, several_blocks(g, n0, n1));
  for_tile_blocks<T>(g, n0, n1, [&](index_t r0, index_t r1, index_t T1, T* V, T* M, index_t ld) {
    input_transform<m>(x, g, r0, r1, 0, g.C, V, ld);
    for (index_t xi = 0; xi < g.a2(); ++xi) u.multiply(xi, T1, V + xi * g.C * ld, ld, M + xi * g.O * ld);
    output_transform<m>(M, g, r0, r1, 0, g.O, bias, false, y, ld);
  });
}

template <int m, class T>
void backward_m(const T* x, const T* dy, const T* U, const Geom& g, index_t n0, index_t n1, T* dU, T* dx,
                bool dx_fresh, bool dU_fresh) {
  const WeightOperands<T> ut(U, g, true, dx && several_blocks(g, n0, n1));
  bool assign_dU = dU_fresh;  // the first tile block's GEMMs assign dU (beta 0: not read), later ones add
  for_tile_blocks<T>(g, n0, n1, [&](index_t r0, index_t r1, index_t T1, T* V, T* M, index_t ld) {
    grad_transform<m>(dy, g, r0, r1, 0, g.O, M, ld);
    if (dU) {
      input_transform<m>(x, g, r0, r1, 0, g.C, V, ld);
      for (index_t xi = 0; xi < g.a2(); ++xi)
        gemm<T>(false, true, g.O, g.C, T1, T(1), M + xi * g.O * ld, ld, V + xi * g.C * ld, ld, assign_dU ? T(0) : T(1),
                dU + xi * g.O * g.C, g.C);
      assign_dU = false;
    }
    if (dx) {
      for (index_t xi = 0; xi < g.a2(); ++xi) ut.multiply(xi, T1, M + xi * g.O * ld, ld, V + xi * g.C * ld);
      input_transform_adjoint<m>(V, g, r0, r1, 0, g.C, dx, ld, dx_fresh);
    }
  });
}

/// U = weight_transform(w) for tile g.m, shape [alpha^2, O, C].
template <class T>
void weight_transform(const T* w, const Geom& g, T* U) {
  g.m == 4 ? weight_transform<4>(w, g.O, g.C, U) : weight_transform<2>(w, g.O, g.C, U);
}
/// dw += adjoint of weight_transform for tile g.m.
template <class T>
void weight_transform_adjoint(const T* dU, const Geom& g, T* dw) {
  g.m == 4 ? weight_transform_adjoint<4>(dU, g.O, g.C, dw) : weight_transform_adjoint<2>(dU, g.O, g.C, dw);
}
/// y = conv3x3_s1(x, w) (+ bias) over images [n0, n1); U = weight_transform(w).
/// GEMMs and transforms use the pool when called outside a parallel region.
template <class T>
void forward(const T* x, const T* U, const T* bias, const Geom& g, index_t n0, index_t n1, T* y) {
  g.m == 4 ? forward_m<4>(x, U, bias, g, n0, n1, y) : forward_m<2>(x, U, bias, g, n0, n1, y);
}
/// Backward over images [n0, n1) (n1 > n0): dU += sum_t Mdy V^T (when dU), dx += adjoint (when dx);
/// dx_fresh: dx of these images is uninitialised and gets the adjoint assigned (no zero-fill);
/// dU_fresh: likewise dU gets the sum assigned.
template <class T>
void backward(const T* x, const T* dy, const T* U, const Geom& g, index_t n0, index_t n1, T* dU, T* dx,
              bool dx_fresh = false, bool dU_fresh = false) {
  g.m == 4 ? backward_m<4>(x, dy, U, g, n0, n1, dU, dx, dx_fresh, dU_fresh)
           : backward_m<2>(x, dy, U, g, n0, n1, dU, dx, dx_fresh, dU_fresh);
}

}  // namespace mssplace::kernels::winograd
