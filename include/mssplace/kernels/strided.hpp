#pragma once
// Stride-2 and stride-4 (de)interleaving of float rows, the Winograd transforms'
// column steps (kernels/winograd.hpp): tile j of a row reads or writes columns
// m j .. m j + alpha - 1, so a row of tiles is m interleaved phases.
//   gather_phases:  dst[k][j] = src[S j + k]             (k < K, j < n; K = 1: one phase)
//   scatter_phases: dst[S j + k] (=, +=) src[k][j] + add  (k < S, j < n)
//   overlap_add:    tiles of alpha = S + 2 columns added into a row they overlap in by 2
// A plain loop does this with one scalar load or store per element (GCC cannot
// vectorise the stride). On x86-64 with GCC >= 12 or Clang the blocks go through
// vector shuffles instead (__builtin_shufflevector), in functions that carry the
// target attribute of their width (core/isa.hpp): blocks of 16, then 8 and 4 lanes
// where the active path is avx512, of 8 and 4 where it is avx2, the plain loop on
// the generic path and for the tail. The shuffles only move values (and the
// overlap-add keeps the plain loop's order of additions), so every path gives the
// same bits.
#include <algorithm>
#include <cstring>
#include <type_traits>
#include <utility>

#include "mssplace/core/isa.hpp"
#include "mssplace/core/shape.hpp"

#if MSSPLACE_X86_DISPATCH && (defined(__clang__) || (defined(__GNUC__) && __GNUC__ >= 12))
#define MSSPLACE_STRIDED_BLOCKS 1
#else
#define MSSPLACE_STRIDED_BLOCKS 0
#endif

namespace mssplace::kernels::strided {

/// Lanes per shuffle block on the active path: 16 (avx512), 8 (avx2), 0 (plain loops).
inline int block_lanes() {
#if MSSPLACE_STRIDED_BLOCKS
  const Isa a = active_isa();
  return a >= Isa::avx512 ? 16 : a >= Isa::avx2 ? 8 : 0;
#else
  return 0;
#endif
}

#if MSSPLACE_STRIDED_BLOCKS
namespace detail {
using f16 = float __attribute__((vector_size(64)));
using f8 = float __attribute__((vector_size(32)));
using f4 = float __attribute__((vector_size(16)));
using f2 = float __attribute__((vector_size(8)));
template <int W>
struct Vec;
template <>
struct Vec<16> {
  using full = f16;
  using half = f8;
};
template <>
struct Vec<8> {
  using full = f8;
  using half = f4;
};
template <>
struct Vec<4> {
  using full = f4;
  using half = f2;
};
template <int W>
using full_t = typename Vec<W>::full;

// Every helper writes its vector through a reference: a vector returned or passed by
// value would make GCC warn (-Wpsabi) in a build without AVX, although no such call exists.
template <int W>
[[gnu::always_inline]] inline void load(full_t<W>& v, const float* p) {
  std::memcpy(&v, p, sizeof v);
}
template <int W>
[[gnu::always_inline]] inline void store(float* p, const full_t<W>& v) {
  std::memcpy(p, &v, sizeof v);
}

// out = phase k of 2 W (S = 2) or 4 W (S = 4) consecutive values.
template <int W, int k, std::size_t... I>
[[gnu::always_inline]] inline void phase2(full_t<W>& out, const full_t<W>& a, const full_t<W>& b,
                                          std::index_sequence<I...>) {
  out = __builtin_shufflevector(a, b, (2 * int(I) + k)...);
}
template <int W, int k, std::size_t... I>
[[gnu::always_inline]] inline void phase4(full_t<W>& out, const full_t<W>& a, const full_t<W>& b, const full_t<W>& c,
                                          const full_t<W>& d, std::index_sequence<I...>) {
  using H = typename Vec<W>::half;
  const H lo = __builtin_shufflevector(a, b, (4 * int(I) + k)...);
  const H hi = __builtin_shufflevector(c, d, (4 * int(I) + k)...);
  out = __builtin_shufflevector(lo, hi, int(I)..., int(I + W / 2)...);
}
// out = vector q of the interleaving of x0, x1 (S = 2) or x0..x3 (S = 4): lane t holds
// element e = W q + t, i.e. x[e % S][e / S].
template <int W, int q, std::size_t... T>
[[gnu::always_inline]] inline void mix2(full_t<W>& out, const full_t<W>& x0, const full_t<W>& x1,
                                        std::index_sequence<T...>) {
  out = __builtin_shufflevector(x0, x1, (int(T) % 2 * W + (W * q + int(T)) / 2)...);
}
template <int W, int q, std::size_t... T>
[[gnu::always_inline]] inline void mix4(full_t<W>& out, const full_t<W>& x0, const full_t<W>& x1, const full_t<W>& x2,
                                        const full_t<W>& x3, std::index_sequence<T...>) {
  const full_t<W> a = __builtin_shufflevector(x0, x1, ((int(T) % 4 == 1) * W + (W * q + int(T)) / 4)...);
  const full_t<W> b = __builtin_shufflevector(x2, x3, ((int(T) % 4 == 3) * W + (W * q + int(T)) / 4)...);
  out = __builtin_shufflevector(a, b, ((int(T) % 4 >= 2) * W + int(T))...);
}
// out = lanes t < S from prev's last S lanes, the rest from cur shifted up by S.
template <int W, int S, std::size_t... T>
[[gnu::always_inline]] inline void shift_in(full_t<W>& out, const full_t<W>& prev, const full_t<W>& cur,
                                            std::index_sequence<T...>) {
  out = __builtin_shufflevector(prev, cur, (int(T) < S ? W - S + int(T) : W + int(T) - S)...);
}

/// dst[k][j0 + l] = src[S (j0 + l) + k], l < W, k < K (K <= 2 S; K < S: the first K phases only);
/// reads src[S j0, S (j0 + W) + (K > S ? S : 0)).
template <int S, int K, int W>
[[gnu::always_inline]] inline void gather_block(const float* src, index_t j0, float* const* dst) {
  static_assert((S == 2 || S == 4) && K >= 1 && K <= 2 * S, "gather_block: stride 2 or 4, 1 <= K <= 2 S");
  constexpr auto half = std::make_index_sequence<W / 2>{};
  constexpr auto lanes = std::make_index_sequence<W>{};
  for (int shift = 0; shift < (K > S ? 2 : 1); ++shift) {  // shift 1: phases S..K-1 = phases 0.. of src + S
    const float* p = src + S * j0 + S * shift;
    const int k0 = S * shift;
    full_t<W> v[4], ph;
    for (int i = 0; i < S; ++i) load<W>(v[i], p + i * W);
    if constexpr (S == 2) {
      phase2<W, 0>(ph, v[0], v[1], lanes), store<W>(dst[k0] + j0, ph);
      if (k0 + 1 < K) phase2<W, 1>(ph, v[0], v[1], lanes), store<W>(dst[k0 + 1] + j0, ph);
    } else {
      phase4<W, 0>(ph, v[0], v[1], v[2], v[3], half), store<W>(dst[k0] + j0, ph);
      if (k0 + 1 < K) phase4<W, 1>(ph, v[0], v[1], v[2], v[3], half), store<W>(dst[k0 + 1] + j0, ph);
      if (k0 + 2 < K) phase4<W, 2>(ph, v[0], v[1], v[2], v[3], half), store<W>(dst[k0 + 2] + j0, ph);
      if (k0 + 3 < K) phase4<W, 3>(ph, v[0], v[1], v[2], v[3], half), store<W>(dst[k0 + 3] + j0, ph);
    }
  }
}

/// y[q] (q < S) = the interleaving of rows[k] + j0 (k < S) into S W consecutive values.
template <int S, int W>
[[gnu::always_inline]] inline void interleave(full_t<W> (&y)[S], const float* const* rows, index_t j0) {
  constexpr auto lanes = std::make_index_sequence<W>{};
  full_t<W> x[S];
  for (int k = 0; k < S; ++k) load<W>(x[k], rows[k] + j0);
  if constexpr (S == 2) {
    mix2<W, 0>(y[0], x[0], x[1], lanes), mix2<W, 1>(y[1], x[0], x[1], lanes);
  } else {
    mix4<W, 0>(y[0], x[0], x[1], x[2], x[3], lanes), mix4<W, 1>(y[1], x[0], x[1], x[2], x[3], lanes);
    mix4<W, 2>(y[2], x[0], x[1], x[2], x[3], lanes), mix4<W, 3>(y[3], x[0], x[1], x[2], x[3], lanes);
  }
}

/// dst[S (j0 + l) + k] = (Add ? dst[..] : 0) + src[k][j0 + l] + add, l < W, k < S.
template <int S, bool Add, int W>
[[gnu::always_inline]] inline void scatter_block(const float* const* src, index_t j0, float add, float* dst) {
  full_t<W> y[S];
  interleave<S, W>(y, src, j0);
  for (int q = 0; q < S; ++q) {
    float* d = dst + S * j0 + W * q;
    if constexpr (Add) {
      full_t<W> old;
      load<W>(old, d);
      store<W>(d, old + (y[q] + add));
    } else {
      store<W>(d, y[q] + add);
    }
  }
}

/// One block of overlap_add (see there): tiles [j0, j0 + W), carry = the previous block's
/// upper contributions (lanes W - S .. W - 1 belong to this block's first S columns).
template <int S, int A, int W>
[[gnu::always_inline]] inline void overlap_block(const float* const* E, index_t j0, full_t<W>& carry, float* dst) {
  constexpr auto lanes = std::make_index_sequence<W>{};
  static const float zero[16] = {};  // the upper phases E[A..2S) that do not exist
  const float* upper[S];
  for (int k = 0; k < S; ++k) upper[k] = S + k < A ? E[S + k] + j0 : zero;
  full_t<W> lo[S], hi[S], up;
  const full_t<W> z{};
  interleave<S, W>(lo, E, j0);
  interleave<S, W>(hi, upper, 0);
  for (int q = 0; q < S; ++q) {  // hi moved S columns on: lanes t < S from the vector before
    shift_in<W, S>(up, q == 0 ? carry : hi[q - 1], hi[q], lanes);
    store<W>(dst + S * j0 + W * q, (z + lo[q]) + up);  // (0 + lo) + hi: the plain loop's order
  }
  carry = hi[S - 1];
}

// The block loops. Each carries the target attribute of its width: GCC lowers generic
// vectors for the function they are compiled in, and a caller that reaches them only
// through core/dispatch.hpp's flattened wrappers is compiled for the build's flags
// (SSE2 without -march), where a shuffle becomes scalar moves. Each returns the first
// tile it did not do.
template <int S, int K, int W>
[[gnu::always_inline]] inline index_t gather_loop(const float* src, index_t src_len, index_t n, float* const* dst,
                                                  index_t room, index_t j) {
  constexpr index_t extra = K > S ? S : 0;
  for (; j < n && j + W <= room && S * (j + W) + extra <= src_len; j += W) gather_block<S, K, W>(src, j, dst);
  return j;
}
template <int S, int K>
MSSPLACE_TARGET_AVX512 index_t gather_avx512(const float* src, index_t src_len, index_t n, float* const* dst, index_t room) {
  index_t j = gather_loop<S, K, 16>(src, src_len, n, dst, room, 0);
  j = gather_loop<S, K, 8>(src, src_len, n, dst, room, j);
  return gather_loop<S, K, 4>(src, src_len, n, dst, room, j);
}
template <int S, int K>
MSSPLACE_TARGET_AVX2 index_t gather_avx2(const float* src, index_t src_len, index_t n, float* const* dst, index_t room) {
  return gather_loop<S, K, 4>(src, src_len, n, dst, room, gather_loop<S, K, 8>(src, src_len, n, dst, room, 0));
}

template <int S, bool Add, int W>
[[gnu::always_inline]] inline index_t scatter_loop(const float* const* src, index_t n, float add, float* dst,
                                                   index_t dst_len, index_t j) {
  for (; j + W <= n && S * (j + W) <= dst_len; j += W) scatter_block<S, Add, W>(src, j, add, dst);
  return j;
}
template <int S, bool Add>
MSSPLACE_TARGET_AVX512 index_t scatter_avx512(const float* const* src, index_t n, float add, float* dst, index_t dst_len) {
  index_t j = scatter_loop<S, Add, 16>(src, n, add, dst, dst_len, 0);
  j = scatter_loop<S, Add, 8>(src, n, add, dst, dst_len, j);
  return scatter_loop<S, Add, 4>(src, n, add, dst, dst_len, j);
}
template <int S, bool Add>
MSSPLACE_TARGET_AVX2 index_t scatter_avx2(const float* const* src, index_t n, float add, float* dst, index_t dst_len) {
  return scatter_loop<S, Add, 4>(src, n, add, dst, dst_len, scatter_loop<S, Add, 8>(src, n, add, dst, dst_len, 0));
}

/// Blocks of overlap_add while W tiles remain (none when n < W); then dst[S j, len) is
/// zeroed and the last block's carry added in (0 + hi, ahead of tile j's own terms).
template <int S, int A, int W>
[[gnu::always_inline]] inline index_t overlap_loop(const float* const* src, index_t n, float* dst, index_t len) {
  if (n < W) return 0;
  full_t<W> carry{};
  index_t j = 0;
  for (; j + W <= n; j += W) overlap_block<S, A, W>(src, j, carry, dst);
  std::fill(dst + S * j, dst + len, 0.0f);
  for (int t = 0; t < S; ++t) dst[S * j + t] += carry[W - S + t];
  return j;
}
template <int S, int A>
MSSPLACE_TARGET_AVX512 index_t overlap_avx512(const float* const* src, index_t n, float* dst, index_t len) {
  return overlap_loop<S, A, 16>(src, n, dst, len);
}
template <int S, int A>
MSSPLACE_TARGET_AVX2 index_t overlap_avx2(const float* const* src, index_t n, float* dst, index_t len) {
  return overlap_loop<S, A, 8>(src, n, dst, len);
}
}  // namespace detail
#endif

/// dst[0, len) = the overlap-add of tiles j < n: tile j adds src[b][j] at S j + b for b < A
/// (A = S + 2: each tile's last 2 columns are the next tile's first 2), in the order of
///   fill(dst, 0); for b < A: for j < n: dst[S j + b] += src[b][j]
/// (len >= S n + 2).
template <int S, int A, class T>
void overlap_add(const T* const* src, index_t n, T* dst, index_t len, int lanes = block_lanes()) {
  static_assert(A == S + 2 && (S == 2 || S == 4), "overlap_add: stride 2 or 4, 2 columns shared");
  index_t j = 0;
#if MSSPLACE_STRIDED_BLOCKS
  if constexpr (std::is_same_v<T, float>) {
    if (lanes >= 16)
      j = detail::overlap_avx512<S, A>(src, n, dst, len);
    else if (lanes >= 8)
      j = detail::overlap_avx2<S, A>(src, n, dst, len);
  }
#endif
  if (j == 0) std::fill(dst, dst + len, T(0));
  // (0 + a) + b == (0 + b) + a for the at most two terms of a column, so the carry going
  // first does not change a bit.
  for (int b = 0; b < A; ++b)
    for (index_t i = j; i < n; ++i) dst[S * i + b] += src[b][i];
}

/// dst[k][j] = src[S j + k] for k < K (1 <= K <= 2 S), j < n. src is readable up to src_len
/// and dst[k] up to room >= n: a block may run past n (computing values nobody reads) where
/// both allow, else the tail takes the plain loop.
template <int S, int K, class T>
void gather_phases(const T* src, index_t src_len, index_t n, T* const* dst, index_t room, int lanes = block_lanes()) {
  index_t j = 0;
#if MSSPLACE_STRIDED_BLOCKS
  if constexpr (std::is_same_v<T, float>) {
    if (lanes >= 16)
      j = detail::gather_avx512<S, K>(src, src_len, n, dst, room);
    else if (lanes >= 8)
      j = detail::gather_avx2<S, K>(src, src_len, n, dst, room);
  }
#endif
  for (int k = 0; k < K; ++k) {
    T* d = dst[k];
    for (index_t i = j; i < n; ++i) d[i] = src[S * i + k];
  }
}

/// dst[S j + k] = src[k][j] + add (Add: dst[S j + k] += src[k][j] + add) for k < S and
/// S j + k < dst_len, j < n.
template <int S, bool Add, class T>
void scatter_phases(const T* const* src, index_t n, T add, T* dst, index_t dst_len, int lanes = block_lanes()) {
  index_t j = 0;
#if MSSPLACE_STRIDED_BLOCKS
  if constexpr (std::is_same_v<T, float>) {
    if (lanes >= 16)
      j = detail::scatter_avx512<S, Add>(src, n, add, dst, dst_len);
    else if (lanes >= 8)
      j = detail::scatter_avx2<S, Add>(src, n, add, dst, dst_len);
  }
#endif
  for (int k = 0; k < S; ++k) {
    const T* s = src[k];
    const index_t end = std::min(n, (dst_len - k + S - 1) / S);  // tiles whose column k is inside
    for (index_t i = j; i < end; ++i) {
      if constexpr (Add)
        dst[S * i + k] += s[i] + add;
      else
        dst[S * i + k] = s[i] + add;
    }
  }
}

}  // namespace mssplace::kernels::strided
