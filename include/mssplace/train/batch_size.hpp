#pragma once
// Batch-size policies. DynamicBatchSize is the MinkLoc/OPR rule (reference
// §8.5): after each epoch, if the epoch mean of the per-batch non-zero-triplet
// rate is below 0.7, new = int(bs * 1.4), rounded down to even, +2 when that
// leaves it unchanged, capped at the limit: 16 -> 22 -> 30 -> 42 -> 58 -> 80
// -> 112 -> 128. FixedBatchSize never changes. A policy is any type with
// `index_t initial() const` and `index_t next(index_t current, double mean_non_zero_rate)`.
#include <algorithm>
#include <concepts>

#include "mssplace/contracts/metric_learning.hpp"
#include "mssplace/core/shape.hpp"

namespace mssplace {

// The BatchSizePolicy concept: contracts/metric_learning.hpp.

struct DynamicBatchSize {
  struct Options {
    index_t initial = 16;
    index_t limit = 128;
    double expansion_rate = 1.4;
    double threshold = 0.7;
  };
  Options opt;
  DynamicBatchSize() = default;
  explicit DynamicBatchSize(Options o) : opt(o) {}

  index_t initial() const { return opt.initial; }
  index_t next(index_t bs, double mean_non_zero_rate) const {
    if (!(mean_non_zero_rate < opt.threshold) || bs >= opt.limit) return bs;
    index_t n = static_cast<index_t>(static_cast<double>(bs) * opt.expansion_rate);
    n -= n % 2;
    if (n == bs) n = bs + 2;
    return std::min(n, opt.limit);
  }
};

struct FixedBatchSize {
  index_t size = 16;
  index_t initial() const { return size; }
  index_t next(index_t bs, double) const { return bs; }
};

static_assert(check_batch_size_policy<DynamicBatchSize>() && check_batch_size_policy<FixedBatchSize>());

/// Calls f with the policy a recipe's flags name (the two policies are different types,
/// so a run-time choice picks which instantiation runs): DynamicBatchSize growing from
/// `initial` up to `limit`, or FixedBatchSize{initial}.
template <class F>
void with_batch_size_policy(bool dynamic, index_t initial, index_t limit, F&& f) {
  if (dynamic)
    f(DynamicBatchSize({.initial = initial, .limit = limit}));
  else
    f(FixedBatchSize{initial});
}

}  // namespace mssplace
