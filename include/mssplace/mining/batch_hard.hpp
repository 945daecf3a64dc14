#pragma once
// BatchHardMiner (OpenPlaceRecognition BatchHardTripletMiner, reference §8.2):
// on the detached distance matrix, per anchor a: hardest positive = argmax of
// D[a, j] over positives (non-positives read as 0), hardest negative = argmin
// over negatives (non-negatives read as +inf); anchors without a positive or a
// negative are dropped. Ties go to the lowest index (torch.max/min on CPU).
#include <limits>
#include <vector>

#include "mssplace/core/tensor.hpp"
#include "mssplace/mining/masks.hpp"

namespace mssplace {

/// Index triplets (anchor, positive, negative), one per kept anchor.
struct Triplets {
  std::vector<index_t> anchors, positives, negatives;
  std::size_t size() const { return anchors.size(); }
};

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
    MinerStats s;
    s.min_neg_dist = std::numeric_limits<double>::infinity();
    for (index_t a = 0; a < n; ++a) {
      // masked max (non-positives count as 0), first index on ties
      index_t p = 0, q = 0;
      T best_p = (masks.positives(a, 0) ? dist[a * n] : T(0));
      T best_n = (masks.negatives(a, 0) ? dist[a * n] : std::numeric_limits<T>::infinity());
      bool has_p = masks.positives(a, 0), has_n = masks.negatives(a, 0);
      for (index_t j = 1; j < n; ++j) {
        const T vp = masks.positives(a, j) ? dist[a * n + j] : T(0);
        const T vn = masks.negatives(a, j) ? dist[a * n + j] : std::numeric_limits<T>::infinity();
        if (vp > best_p) best_p = vp, p = j;
        if (vn < best_n) best_n = vn, q = j;
        has_p = has_p || masks.positives(a, j);
        has_n = has_n || masks.negatives(a, j);
      }
      if (!has_p || !has_n) continue;
      t.anchors.push_back(a);
      t.positives.push_back(p);
      t.negatives.push_back(q);
      s.mean_pos_dist += double(best_p);
      s.mean_neg_dist += double(best_n);
      s.max_pos_dist = std::max(s.max_pos_dist, double(best_p));
      s.min_neg_dist = std::min(s.min_neg_dist, double(best_n));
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
};

}  // namespace mssplace
