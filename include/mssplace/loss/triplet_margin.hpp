#pragma once
// TripletMarginLoss (pytorch-metric-learning TripletMarginLoss(margin=0.2,
// swap=True) with AvgNonZeroReducer, as OpenPlaceRecognition uses it, §8.2):
//   l_t = max(0, d(a,p) - min(d(a,n), d(p,n)) + margin)       (swap)
//   loss = mean of l_t over the triplets with l_t > 0; 0 when there are none
// Distances are recomputed with gradient by the Distance policy. At a tie
// d(a,n) == d(p,n) the gradient is split equally (torch.min's rule).
#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>
#include <vector>

#include "mssplace/contracts/metric_learning.hpp"
#include "mssplace/loss/distance.hpp"

namespace mssplace {

// LossStats and LossResult: contracts/metric_learning.hpp.

template <Distance D = EuclideanDistance>
struct TripletMarginLoss {
  struct Options {
    double margin = 0.2;
    bool swap = true;
  };
  Options opt;
  D distance;

  TripletMarginLoss() = default;
  explicit TripletMarginLoss(Options o, D d = {}) : opt(o), distance(d) {}

  template <class T>
  LossResult<T> operator()(const Var<T>& emb, const Triplets& t) const {
    auto& ctx = emb.context();
    LossResult<T> r;
    r.stats.num_triplets = static_cast<index_t>(t.size());
    if (t.size() == 0) {
      // zero loss that still depends on emb, so backward() gives zero gradients
      r.loss = ctx.record("triplet_margin", Tensor<T>(Shape{}), {emb},
                          [emb](Context<T>& c, const Tensor<T>&) { c.grad_sink(emb); });
      return r;
    }
    std::vector<index_t> i_all, j_all;
    const std::size_t k = t.size();
    i_all.reserve(3 * k);
    j_all.reserve(3 * k);
    i_all.insert(i_all.end(), t.anchors.begin(), t.anchors.end());
    j_all.insert(j_all.end(), t.positives.begin(), t.positives.end());
    i_all.insert(i_all.end(), t.anchors.begin(), t.anchors.end());
    j_all.insert(j_all.end(), t.negatives.begin(), t.negatives.end());
    i_all.insert(i_all.end(), t.positives.begin(), t.positives.end());
    j_all.insert(j_all.end(), t.negatives.begin(), t.negatives.end());
    Var<T> d = distance.pairs(emb, std::move(i_all), std::move(j_all));  // [3k]: ap | an | pn

    // The reduction is one small op. Forward as documented above.
    // Backward: for an active triplet (l_t > 0), dl/dd_ap = 1/m, and dl/dd_an,
    // dl/dd_pn = -1/m to the smaller one (each -1/(2m) at a tie, swap only),
    // m = number of active triplets; inactive triplets get 0.
    const Tensor<T>& dv = d.value();
    std::vector<signed char> which(k, -1);  // -1: inactive (l_t <= 0), 0: an, 1: pn, 2: tie
    double total = 0, sum_ap = 0, sum_neg = 0;
    index_t active = 0;
    bool finite = true;  // a NaN/Inf distance makes the loss NaN (never a silent 0)
    for (std::size_t q = 0; q < k; ++q) {
      const T ap = dv[static_cast<index_t>(q)], an = dv[static_cast<index_t>(k + q)],
              pn = dv[static_cast<index_t>(2 * k + q)];
      T neg = an;
      signed char w = 0;
      if (opt.swap) {
        if (pn < an) neg = pn, w = 1;
        else if (pn == an) w = 2;
      }
      const double l = double(ap) - double(neg) + opt.margin;
      finite = finite && std::isfinite(l);
      sum_ap += double(ap);
      sum_neg += double(neg);
      if (l > 0) {
        total += l;
        ++active;
        which[q] = w;
      }
    }
    r.stats.num_non_zero = active;
    r.stats.non_zero_rate = double(active) / double(k);
    r.stats.mean_pos_dist = sum_ap / double(k);
    r.stats.mean_neg_dist = sum_neg / double(k);
    const double value = !finite ? std::numeric_limits<double>::quiet_NaN() : active ? total / double(active) : 0.0;
    r.stats.loss = value;
    r.loss = ctx.record("triplet_margin", Tensor<T>::full(Shape{}, T(value)), {d},
                        [d, which = std::move(which), active, k](Context<T>& c, const Tensor<T>& g) {
                          auto* gd = c.grad_sink(d);
                          if (!gd || active == 0) return;
                          const T s = g[0] / T(active);
                          for (std::size_t q = 0; q < k; ++q) {
                            if (which[q] < 0) continue;
                            (*gd)[static_cast<index_t>(q)] += s;
                            if (which[q] == 0) (*gd)[static_cast<index_t>(k + q)] -= s;
                            else if (which[q] == 1) (*gd)[static_cast<index_t>(2 * k + q)] -= s;
                            else {
                              (*gd)[static_cast<index_t>(k + q)] -= s / 2;
                              (*gd)[static_cast<index_t>(2 * k + q)] -= s / 2;
                            }
                          }
                        });
    return r;
  }
};

TripletMarginLoss()->TripletMarginLoss<EuclideanDistance>;
static_assert(check_triplet_loss<TripletMarginLoss<>>());

}  // namespace mssplace
