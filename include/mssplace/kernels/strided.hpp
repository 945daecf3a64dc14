#pragma once
// Stride-2 and stride-4 (de)interleaving of float rows, the Winograd transforms'
// column steps (kernels/winograd.hpp): tile j of a row reads or writes columns
// m j .. m j + alpha - 1, so a row of tiles is m interleaved phases.
//   gather_phases:  dst[k][j] = src[S j + k]             (k < K, j < n)
//   scatter_phases: dst[S j + k] (=, +=) src[k][j] + add  (k < S, j < n)
// A plain loop does this with one scalar load or store per element (GCC cannot
// vectorise the stride). With GCC >= 12 or Clang the blocks go through vector
// shuffles instead (__builtin_shufflevector): blocks of 16 lanes, then of 8 and 4
// where the active path is avx512, of 8 and 4 where it is avx2 (GCC lowers a 16-lane
// shuffle to scalar moves there), the plain loop on the generic path and for the tail. The shuffles only
// move values, so every path gives the same bits.
#include <algorithm>
#include <cstring>
#include <type_traits>
#include <utility>

#include "mssplace/core/isa.hpp"
#include "mssplace/core/shape.hpp"

#if defined(__clang__) || (defined(__GNUC__) && __GNUC__ >= 12)
#define MSSPLACE_SHUFFLEVECTOR 1
#else
#define MSSPLACE_SHUFFLEVECTOR 0
#endif

namespace mssplace::kernels::strided {

/// Lanes per shuffle block on the active path: 16 (avx512), 8 (avx2), 0 (plain loops).
inline int block_lanes() {
#if MSSPLACE_SHUFFLEVECTOR && MSSPLACE_X86_DISPATCH
  const Isa a = active_isa();
  return a >= Isa::avx512 ? 16 : a >= Isa::avx2 ? 8 : 0;
#else
  return 0;
#endif
}

#if MSSPLACE_SHUFFLEVECTOR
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

template <int W>
[[gnu::always_inline]] inline full_t<W> load(const float* p) {
  full_t<W> v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
template <int W>
[[gnu::always_inline]] inline void store(float* p, const full_t<W>& v) {
  std::memcpy(p, &v, sizeof v);
}

// Phase k of 2 W (S = 2) or 4 W (S = 4) consecutive values.
template <int W, int k, std::size_t... I>
[[gnu::always_inline]] inline full_t<W> phase2(const full_t<W>& a, const full_t<W>& b, std::index_sequence<I...>) {
  return __builtin_shufflevector(a, b, (2 * int(I) + k)...);
}
template <int W, int k, std::size_t... I>
[[gnu::always_inline]] inline full_t<W> phase4(const full_t<W>& a, const full_t<W>& b, const full_t<W>& c,
                                               const full_t<W>& d, std::index_sequence<I...>) {
  using H = typename Vec<W>::half;
  const H lo = __builtin_shufflevector(a, b, (4 * int(I) + k)...);
  const H hi = __builtin_shufflevector(c, d, (4 * int(I) + k)...);
  return __builtin_shufflevector(lo, hi, int(I)..., int(I + W / 2)...);
}
// Output vector q of the interleaving of x0, x1 (S = 2) or x0..x3 (S = 4): lane t holds
// element e = W q + t, i.e. x[e % S][e / S].
template <int W, int q, std::size_t... T>
[[gnu::always_inline]] inline full_t<W> mix2(const full_t<W>& x0, const full_t<W>& x1, std::index_sequence<T...>) {
  return __builtin_shufflevector(x0, x1, (int(T) % 2 * W + (W * q + int(T)) / 2)...);
}
template <int W, int q, std::size_t... T>
[[gnu::always_inline]] inline full_t<W> mix4(const full_t<W>& x0, const full_t<W>& x1, const full_t<W>& x2,
                                             const full_t<W>& x3, std::index_sequence<T...>) {
  const full_t<W> a = __builtin_shufflevector(x0, x1, ((int(T) % 4 == 1) * W + (W * q + int(T)) / 4)...);
  const full_t<W> b = __builtin_shufflevector(x2, x3, ((int(T) % 4 == 3) * W + (W * q + int(T)) / 4)...);
  return __builtin_shufflevector(a, b, ((int(T) % 4 >= 2) * W + int(T))...);
}

// Lanes t < S from prev's last S lanes, the rest from cur shifted up by S.
template <int W, int S, std::size_t... T>
[[gnu::always_inline]] inline full_t<W> shift_in(const full_t<W>& prev, const full_t<W>& cur, std::index_sequence<T...>) {
  return __builtin_shufflevector(prev, cur, (int(T) < S ? W - S + int(T) : W + int(T) - S)...);
}

/// dst[k][j0 + l] = src[S (j0 + l) + k], l < W, k < K (K <= 2 S); reads src[S j0, S (j0 + W) + (K > S ? S : 0)).
template <int S, int K, int W>
[[gnu::always_inline]] inline void gather_block(const float* src, index_t j0, float* const* dst) {
  static_assert((S == 2 || S == 4) && K >= S && K <= 2 * S, "gather_block: stride 2 or 4, S <= K <= 2 S");
  constexpr auto half = std::make_index_sequence<W / 2>{};
  constexpr auto lanes = std::make_index_sequence<W>{};
  for (int shift = 0; shift < (K > S ? 2 : 1); ++shift) {  // shift 1: phases S..K-1 = phases 0.. of src + S
    const float* p = src + S * j0 + S * shift;
    const int k0 = S * shift;
    if constexpr (S == 2) {
      const full_t<W> a = load<W>(p), b = load<W>(p + W);
      store<W>(dst[k0] + j0, phase2<W, 0>(a, b, lanes));
      if (k0 + 1 < K) store<W>(dst[k0 + 1] + j0, phase2<W, 1>(a, b, lanes));
    } else {
      const full_t<W> a = load<W>(p), b = load<W>(p + W), c = load<W>(p + 2 * W), d = load<W>(p + 3 * W);
      store<W>(dst[k0] + j0, phase4<W, 0>(a, b, c, d, half));
      if (k0 + 1 < K) store<W>(dst[k0 + 1] + j0, phase4<W, 1>(a, b, c, d, half));
      if (k0 + 2 < K) store<W>(dst[k0 + 2] + j0, phase4<W, 2>(a, b, c, d, half));
      if (k0 + 3 < K) store<W>(dst[k0 + 3] + j0, phase4<W, 3>(a, b, c, d, half));
    }
  }
}

/// dst[S (j0 + l) + k] = (Add ? dst[..] : 0) + src[k][j0 + l] + add, l < W, k < S.
template <int S, bool Add, int W>
[[gnu::always_inline]] inline void scatter_block(const float* const* src, index_t j0, float add, float* dst) {
  constexpr auto lanes = std::make_index_sequence<W>{};
  full_t<W> y[S];
  if constexpr (S == 2) {
    const full_t<W> x0 = load<W>(src[0] + j0), x1 = load<W>(src[1] + j0);
    y[0] = mix2<W, 0>(x0, x1, lanes), y[1] = mix2<W, 1>(x0, x1, lanes);
  } else {
    const full_t<W> x0 = load<W>(src[0] + j0), x1 = load<W>(src[1] + j0), x2 = load<W>(src[2] + j0),
                    x3 = load<W>(src[3] + j0);
    y[0] = mix4<W, 0>(x0, x1, x2, x3, lanes), y[1] = mix4<W, 1>(x0, x1, x2, x3, lanes);
    y[2] = mix4<W, 2>(x0, x1, x2, x3, lanes), y[3] = mix4<W, 3>(x0, x1, x2, x3, lanes);
  }
  for (int q = 0; q < S; ++q) {
    float* d = dst + S * j0 + W * q;
    if constexpr (Add)
      store<W>(d, load<W>(d) + (y[q] + add));
    else
      store<W>(d, y[q] + add);
  }
}
/// One block of overlap_add (see there): tiles [j0, j0 + W), carry = the previous block's
/// upper contributions (lanes W - S .. W - 1 belong to this block's first S columns).
template <int S, int A, int W>
[[gnu::always_inline]] inline void overlap_block(const float* const* E, index_t j0, full_t<W>& carry, float* dst) {
  constexpr auto lanes = std::make_index_sequence<W>{};
  full_t<W> lo[S], hi[S];
  const full_t<W> z{};
  if constexpr (S == 2) {
    const full_t<W> e0 = load<W>(E[0] + j0), e1 = load<W>(E[1] + j0), e2 = load<W>(E[2] + j0), e3 = load<W>(E[3] + j0);
    lo[0] = mix2<W, 0>(e0, e1, lanes), lo[1] = mix2<W, 1>(e0, e1, lanes);
    hi[0] = mix2<W, 0>(e2, e3, lanes), hi[1] = mix2<W, 1>(e2, e3, lanes);
  } else {
    const full_t<W> e0 = load<W>(E[0] + j0), e1 = load<W>(E[1] + j0), e2 = load<W>(E[2] + j0), e3 = load<W>(E[3] + j0);
    const full_t<W> e4 = load<W>(E[4] + j0), e5 = load<W>(E[5] + j0);
    lo[0] = mix4<W, 0>(e0, e1, e2, e3, lanes), lo[1] = mix4<W, 1>(e0, e1, e2, e3, lanes);
    lo[2] = mix4<W, 2>(e0, e1, e2, e3, lanes), lo[3] = mix4<W, 3>(e0, e1, e2, e3, lanes);
    hi[0] = mix4<W, 0>(e4, e5, z, z, lanes), hi[1] = mix4<W, 1>(e4, e5, z, z, lanes);
    hi[2] = mix4<W, 2>(e4, e5, z, z, lanes), hi[3] = mix4<W, 3>(e4, e5, z, z, lanes);
  }
  for (int q = 0; q < S; ++q) {  // hi moved S columns on: lanes t < S from the vector before
    const full_t<W> prev = q == 0 ? carry : hi[q - 1];
    const full_t<W> up = shift_in<W, S>(prev, hi[q], lanes);
    store<W>(dst + S * j0 + W * q, (z + lo[q]) + up);  // (0 + lo) + hi: the plain loop's order
  }
  carry = hi[S - 1];
}
}  // namespace detail
#endif

/// dst[0, len) = the overlap-add of tiles j < n: tile j adds src[b][j] at S j + b for b < A
/// (A = S + 2: each tile's last 2 columns are the next tile's first 2), in the order of
///   fill(dst, 0); for b < A: for j < n: dst[S j + b] += src[b][j]
/// (len >= S n + 2; src[b] readable up to n rounded up to 16).
template <int S, int A, class T>
void overlap_add(const T* const* src, index_t n, T* dst, index_t len, int lanes = block_lanes()) {
  static_assert(A == S + 2 && (S == 2 || S == 4), "overlap_add: stride 2 or 4, 2 columns shared");
  index_t j = 0;
#if MSSPLACE_SHUFFLEVECTOR
  if constexpr (std::is_same_v<T, float>) {
    const int W = lanes >= 16 ? 16 : lanes >= 8 ? 8 : 0;
    if (W == 16 && n >= 16) {
      detail::full_t<16> carry{};
      for (; j + 16 <= n; j += 16) detail::overlap_block<S, A, 16>(src, j, carry, dst);
      std::fill(dst + S * j, dst + len, T(0));
      for (int t = 0; t < S; ++t) dst[S * j + t] += carry[16 - S + t];  // 0 + hi, ahead of tile j's lo
    } else if (W == 8 && n >= 8) {
      detail::full_t<8> carry{};
      for (; j + 8 <= n; j += 8) detail::overlap_block<S, A, 8>(src, j, carry, dst);
      std::fill(dst + S * j, dst + len, T(0));
      for (int t = 0; t < S; ++t) dst[S * j + t] += carry[8 - S + t];
    }
  }
#endif
  if (j == 0) std::fill(dst, dst + len, T(0));
  // (0 + a) + b == (0 + b) + a for the at most two terms of a column, so the carry going
  // first does not change a bit.
  for (int b = 0; b < A; ++b)
    for (index_t i = j; i < n; ++i) dst[S * i + b] += src[b][i];
}

/// dst[k][j] = src[S j + k] for k < K (S <= K <= 2 S), j < n. src is readable up to src_len
/// and dst[k] up to room >= n: a block may run past n (computing values nobody reads) where
/// both allow, else the tail takes the plain loop.
template <int S, int K, class T>
void gather_phases(const T* src, index_t src_len, index_t n, T* const* dst, index_t room, int lanes = block_lanes()) {
  index_t j = 0;
#if MSSPLACE_SHUFFLEVECTOR
  if constexpr (std::is_same_v<T, float>) {
    constexpr index_t extra = K > S ? S : 0;
    auto fits = [&](index_t W) { return j < n && j + W <= room && S * (j + W) + extra <= src_len; };
    if (lanes >= 16)
      for (; fits(16); j += 16) detail::gather_block<S, K, 16>(src, j, dst);
    if (lanes >= 8) {
      for (; fits(8); j += 8) detail::gather_block<S, K, 8>(src, j, dst);
      for (; fits(4); j += 4) detail::gather_block<S, K, 4>(src, j, dst);
    }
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
#if MSSPLACE_SHUFFLEVECTOR
  if constexpr (std::is_same_v<T, float>) {
    auto fits = [&](index_t W) { return j + W <= n && S * (j + W) <= dst_len; };
    if (lanes >= 16)
      for (; fits(16); j += 16) detail::scatter_block<S, Add, 16>(src, j, add, dst);
    if (lanes >= 8) {
      for (; fits(8); j += 8) detail::scatter_block<S, Add, 8>(src, j, add, dst);
      for (; fits(4); j += 4) detail::scatter_block<S, Add, 4>(src, j, add, dst);
    }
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
