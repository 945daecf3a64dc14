#pragma once
// BatchHardMiner (OpenPlaceRecognition BatchHardTripletMiner, reference §8.2):
// on the detached distance matrix, per anchor a: hardest positive = argmax of
// D[a, j] over positives (non-positives read as 0), hardest negative = argmin
// over negatives (non-negatives read as +inf); anchors without a positive or a
// negative are dropped. Ties go to the lowest index (torch.max/min on CPU).
#include <limits>
#include <type_traits>
#include <vector>

#include "mssplace/contracts/metric_learning.hpp"
#include "mssplace/core/simd.hpp"
#include "mssplace/core/tensor.hpp"
#include "mssplace/mining/masks.hpp"

namespace mssplace {

struct MinerStats {
  double mean_pos_dist = 0, mean_neg_dist = 0, max_pos_dist = 0, min_neg_dist = 0;
};

struct BatchHardMiner {
  MinerStats last_stats;

  template <class T>
  Triplets mine(const Tensor<T>& dist, const BatchMasks& masks) {
    const index_t n = dist.dim(0);
    MSSPLACE_CHECK(dist.rank() == 2 && dist.dim(1) == n && masks.positives.n == n && masks.negatives.n == n,
                   ShapeError, "BatchHardMiner: distance matrix ", dist.shape().str(), " and masks of size ",
                   masks.positives.n, " do not match");
    Triplets t;
    t.anchors.reserve(static_cast<std::size_t>(n));
    t.positives.reserve(static_cast<std::size_t>(n));
    t.negatives.reserve(static_cast<std::size_t>(n));
    MinerStats s;
    s.min_neg_dist = std::numeric_limits<double>::infinity();
    for (index_t a = 0; a < n; ++a) {
      const RowPick<T> r = pick(dist.data() + a * n, masks.positives.bits.data() + a * n,
                                masks.negatives.bits.data() + a * n, n);
      if (!r.has_p || !r.has_n) continue;
      t.anchors.push_back(a);
      t.positives.push_back(r.p);
      t.negatives.push_back(r.q);
      s.mean_pos_dist += double(r.best_p);
      s.mean_neg_dist += double(r.best_n);
      s.max_pos_dist = std::max(s.max_pos_dist, double(r.best_p));
      s.min_neg_dist = std::min(s.min_neg_dist, double(r.best_n));
    }
    if (t.size()) {
      s.mean_pos_dist /= double(t.size());
      s.mean_neg_dist /= double(t.size());
    } else {
      s.min_neg_dist = 0;
    }
    last_stats = s;
    return t;
  }

 private:
  template <class T>
  struct RowPick {
    index_t p = 0, q = 0;
    T best_p, best_n;
    bool has_p = false, has_n = false;
  };

  /// One anchor's row: masked max (non-positives count as 0) and masked min
  /// (non-negatives count as +inf), first index on ties; a NaN at j = 0 wins,
  /// later NaNs lose (strict comparisons, as torch.max/min's CPU loop).
  template <class T>
  static RowPick<T> pick_scalar(const T* d, const unsigned char* pos, const unsigned char* neg, index_t n) {
    RowPick<T> r;
    r.best_p = pos[0] ? d[0] : T(0);
    r.best_n = neg[0] ? d[0] : std::numeric_limits<T>::infinity();
    r.has_p = pos[0], r.has_n = neg[0];
    for (index_t j = 1; j < n; ++j) {
      const T vp = pos[j] ? d[j] : T(0);
      const T vn = neg[j] ? d[j] : std::numeric_limits<T>::infinity();
      if (vp > r.best_p) r.best_p = vp, r.p = j;
      if (vn < r.best_n) r.best_n = vn, r.q = j;
      r.has_p = r.has_p || pos[j];
      r.has_n = r.has_n || neg[j];
    }
    return r;
  }

  /// The same picks, 16 columns at a time for float rows without NaN (on the
  /// avx512 path; core/simd.hpp).
  template <class T>
  static RowPick<T> pick(const T* d, const unsigned char* pos, const unsigned char* neg, index_t n) {
#if MSSPLACE_VECTOR_EXT
    if constexpr (std::is_same_v<T, float>) {
      if (active_isa() == Isa::avx512) {
        RowPick<T> r;
        if (pick16(d, pos, neg, n, r)) return r;
      }
    }
#endif
    return pick_scalar(d, pos, neg, n);
  }

#if MSSPLACE_VECTOR_EXT
  /// Each lane keeps its best value and the first index reaching it; the row's
  /// pick is the best over lanes and, among lanes that reach it, the lowest
  /// index. False where the row holds a NaN (the scalar loop decides then).
  MSSPLACE_TARGET_AVX512 static bool pick16(const float* d, const unsigned char* pos, const unsigned char* neg,
                                            index_t n, RowPick<float>& r) {
    using namespace simd;
    const float inf = std::numeric_limits<float>::infinity();
    f32x16 bp = f32x16{} - inf, bn = f32x16{} + inf;
    i32x16 ip{}, iq{}, any_p{}, any_n{}, nan{};
    i32x16 idx = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15};
    index_t j = 0;
    for (; j + 16 <= n; j += 16, idx += 16) {
      const f32x16 v = load(d + j);
      const i32x16 mp = load_flags(pos + j), mn = load_flags(neg + j);
      const f32x16 vp = mp ? v : f32x16{}, vn = mn ? v : f32x16{} + inf;
      const i32x16 up = vp > bp, un = vn < bn;
      bp = up ? vp : bp, ip = up ? idx : ip;
      bn = un ? vn : bn, iq = un ? idx : iq;
      any_p |= mp, any_n |= mn, nan |= v != v;
    }
    constexpr int none = std::numeric_limits<int>::max();
    const i32x16 nones = i32x16{} + none;
    r.best_p = reduce_max(bp), r.best_n = reduce_min(bn);
    // lanes that never improved on -inf / +inf hold index 0, as the scalar loop's start
    r.p = reduce_min(bp == r.best_p ? ip : nones), r.q = reduce_min(bn == r.best_n ? iq : nones);
    r.has_p = reduce_or(any_p) != 0, r.has_n = reduce_or(any_n) != 0;
    bool has_nan = reduce_or(nan) != 0;
    for (; j < n; ++j) {  // the last n % 16 columns, in order
      const float vp = pos[j] ? d[j] : 0.0f, vn = neg[j] ? d[j] : inf;
      has_nan = has_nan || d[j] != d[j];
      if (vp > r.best_p) r.best_p = vp, r.p = j;
      if (vn < r.best_n) r.best_n = vn, r.q = j;
      r.has_p = r.has_p || pos[j], r.has_n = r.has_n || neg[j];
    }
    return !has_nan;
  }
#endif
};

static_assert(check_miner<BatchHardMiner>());

}  // namespace mssplace
