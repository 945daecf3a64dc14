#pragma once
// BatchSampler: batches of positive pairs (OpenPlaceRecognition/MinkLoc
// BatchSampler, reference §8.4). Each batch is a1, a1+, a2, a2+, ... where
// ai+ is a positive (0 < d < 10 m) of ai, preferring positives not yet used
// this epoch. Seeded; batches are regenerated every epoch from the same
// running generator, so epoch k's batches depend only on the seed and k.
// Skip policy: a batch without any valid triplet (no anchor has a negative in
// it) is dropped and counted in skipped_batches(); an epoch left with no batch
// at all is the trainer's error.
// The stream is mssplace's Rng, not numpy's PCG64: the algorithm is the
// reference's, the particular shuffles are not (documented in docs/policies.md).
#include <algorithm>
#include <vector>

#include "mssplace/contracts/metric_learning.hpp"
#include "mssplace/core/rng.hpp"
#include "mssplace/train/neighbours.hpp"

namespace mssplace {

struct BatchSamplerOptions {
  index_t batch_size = 16;
  index_t positives_per_group = 2;
  bool drop_last = true;
  index_t max_batches = 0;  ///< 0: no limit
  std::uint64_t seed = 3121999;
};

class BatchSampler {
 public:
  BatchSampler(const NeighbourIndex& index, BatchSamplerOptions opt = {}) : index_(&index), opt_(opt), rng_(opt.seed) {
    MSSPLACE_CHECK(opt.batch_size >= 2 * opt.positives_per_group, ValueError, "BatchSampler: batch_size ",
                   opt.batch_size, " must be at least 2 x positives_per_group (", 2 * opt.positives_per_group, ")");
    MSSPLACE_CHECK(opt.positives_per_group >= 2, ValueError, "BatchSampler: positives_per_group must be >= 2");
  }

  index_t batch_size() const { return opt_.batch_size; }
  void set_batch_size(index_t b) {
    MSSPLACE_CHECK(b >= 2 * opt_.positives_per_group, ValueError, "BatchSampler: batch size ", b, " too small");
    opt_.batch_size = b;
  }
  Rng& rng() { return rng_; }
  const BatchSamplerOptions& options() const { return opt_; }

  /// The batches of one epoch (list of dataset row indices each).
  std::vector<std::vector<index_t>> epoch() {
    const index_t n = static_cast<index_t>(index_->size());
    std::vector<index_t> unused(static_cast<std::size_t>(n));
    for (index_t i = 0; i < n; ++i) unused[static_cast<std::size_t>(i)] = i;
    std::vector<unsigned char> is_unused(static_cast<std::size_t>(n), 1);
    std::vector<index_t> where(static_cast<std::size_t>(n));  // position of each element in `unused`
    for (index_t i = 0; i < n; ++i) where[static_cast<std::size_t>(i)] = i;
    std::vector<std::vector<index_t>> batches;
    std::vector<index_t> batch;
    skipped_ = 0;
    const index_t ppg = opt_.positives_per_group;
    // O(1) removal: swap with the last element (the order of `unused` is
    // irrelevant: anchors are drawn uniformly from it)
    auto remove_unused = [&](index_t e) {
      const index_t w = where[static_cast<std::size_t>(e)];
      const index_t last = unused.back();
      unused[static_cast<std::size_t>(w)] = last;
      where[static_cast<std::size_t>(last)] = w;
      unused.pop_back();
      is_unused[static_cast<std::size_t>(e)] = 0;
    };
    while (true) {
      if (static_cast<index_t>(batch.size()) >= opt_.batch_size || unused.empty()) {
        if (static_cast<index_t>(batch.size()) >= 2 * ppg) {
          if (opt_.drop_last && static_cast<index_t>(batch.size()) < opt_.batch_size) break;
          if (has_triplet(batch)) batches.push_back(std::move(batch));
          else ++skipped_;
          batch.clear();
          if (opt_.max_batches && static_cast<index_t>(batches.size()) >= opt_.max_batches) break;
        }
        if (unused.empty()) break;
      }
      const index_t a = unused[static_cast<std::size_t>(rng_.below(unused.size()))];
      remove_unused(a);
      const auto& P = index_->positives(a);
      if (static_cast<index_t>(P.size()) < ppg - 1) continue;
      std::vector<index_t> pu, pn;
      for (index_t e : P) (is_unused[static_cast<std::size_t>(e)] ? pu : pn).push_back(e);
      batch.push_back(a);
      for (index_t r = 0; r < ppg - 1; ++r) {
        index_t e;
        if (!pu.empty()) {
          const std::size_t k = static_cast<std::size_t>(rng_.below(pu.size()));
          e = pu[k];
          pu.erase(pu.begin() + static_cast<std::ptrdiff_t>(k));
          remove_unused(e);
        } else {
          const std::size_t k = static_cast<std::size_t>(rng_.below(pn.size()));
          e = pn[k];
          pn.erase(pn.begin() + static_cast<std::ptrdiff_t>(k));
        }
        batch.push_back(e);
      }
    }
    return batches;
  }

  /// Batches the last epoch() dropped because no anchor had both a positive and
  /// a negative in them (every place within 50 m of every other): such a batch
  /// gives the miner no triplet, so a step would only apply weight decay.
  index_t skipped_batches() const { return skipped_; }

 private:
  // Some anchor with a positive (by construction its group) and a negative (d >= 50 m) in the batch.
  bool has_triplet(const std::vector<index_t>& batch) const {
    for (index_t a : batch) {
      const auto& nn = index_->non_negatives(a);
      for (index_t k : batch)
        if (!std::binary_search(nn.begin(), nn.end(), k)) return true;
    }
    return false;
  }

  index_t skipped_ = 0;
  const NeighbourIndex* index_;
  BatchSamplerOptions opt_;
  Rng rng_;
};

/// The reference's sampler policy (the Trainer's default): a BatchSampler of positive pairs per epoch.
struct PairSampler {
  index_t positives_per_group = 2;
  bool drop_last = true;
  SampledEpoch epoch(const NeighbourIndex& index, const SamplerRequest& r) const {
    BatchSampler s(index, {.batch_size = r.batch_size, .positives_per_group = positives_per_group, .drop_last = drop_last,
                           .max_batches = r.max_batches, .seed = r.seed});
    SampledEpoch e{s.epoch(), 0};
    e.skipped_batches = s.skipped_batches();
    return e;
  }
};
static_assert(check_sampler<PairSampler>());

}  // namespace mssplace
