#pragma once
// PrefetchLoader: loads batches of samples on background threads into a bounded
// queue (a Prefetcher, data/prefetch.hpp, of whole batches) so that file I/O and
// decoding overlap the training step. These threads only do
// I/O and decoding (serial code; do not call parallel_for from a load function),
// the compute pool stays OpenMP's.
// Deterministic: batches come out in the given order whatever the thread timing,
// and sample j of batch b gets its own Rng seeded from (seed, b, j), so the
// augmentations are the same for any number of workers.
// Bad samples: with BadSamplePolicy::fail the first mssplace::Error of a batch is
// rethrown by next() for that batch; with skip the sample is left out of its
// batch and listed in bad_samples().
#include <algorithm>
#include <cstdint>
#include <exception>
#include <functional>
#include <mutex>
#include <optional>
#include <vector>

#include "mssplace/core/error.hpp"
#include "mssplace/core/rng.hpp"
#include "mssplace/data/prefetch.hpp"
#include "mssplace/data/sample.hpp"

namespace mssplace::data {

struct LoaderOptions {
  int workers = 2;         ///< background threads (0 = load in next() on the calling thread)
  int queue = 4;           ///< batches loaded ahead at most
  std::uint64_t seed = 0;  ///< per-sample Rng seeds derive from it
  BadSamplePolicy on_bad = BadSamplePolicy::fail;
};

/// [0, n) shuffled with the seed (Fisher-Yates on Rng), cut into batches.
inline std::vector<std::vector<index_t>> shuffled_batches(index_t n, index_t batch_size, std::uint64_t seed,
                                                          bool drop_last = false, bool shuffle = true) {
  MSSPLACE_CHECK(batch_size > 0, ValueError, "shuffled_batches: batch_size ", batch_size);
  std::vector<index_t> idx(static_cast<std::size_t>(n));
  for (index_t i = 0; i < n; ++i) idx[static_cast<std::size_t>(i)] = i;
  if (shuffle) {
    Rng rng(seed);
    for (index_t i = n - 1; i > 0; --i)
      std::swap(idx[static_cast<std::size_t>(i)], idx[rng.below(static_cast<std::uint64_t>(i + 1))]);
  }
  std::vector<std::vector<index_t>> out;
  for (index_t s = 0; s < n; s += batch_size) {
    const index_t e = std::min(n, s + batch_size);
    if (drop_last && e - s < batch_size) break;
    out.emplace_back(idx.begin() + s, idx.begin() + e);
  }
  return out;
}

template <class Item>
class PrefetchLoader {
 public:
  using LoadFn = std::function<Item(index_t index, Rng& rng)>;

  PrefetchLoader(LoadFn load, std::vector<std::vector<index_t>> batches, LoaderOptions o = {})
      : load_(std::move(load)), batches_(std::move(batches)), opt_(check(o)),
        ahead_([this](std::size_t b) { return load_batch(b); }, batches_.size(), {.workers = o.workers, .queue = o.queue}) {}

  index_t num_batches() const { return static_cast<index_t>(batches_.size()); }

  /// The next batch in order, or nullopt after the last one.
  std::optional<std::vector<Item>> next() {
    std::optional<Slot> s = ahead_.next();
    if (!s) return std::nullopt;
    {
      std::lock_guard<std::mutex> lk(mu_);
      for (auto& bs : s->bad) bad_.push_back(std::move(bs));
    }
    if (s->error) std::rethrow_exception(s->error);
    return std::move(s->items);
  }

  /// Samples left out so far (skip policy), in batch order.
  std::vector<BadSample> bad_samples() const {
    std::lock_guard<std::mutex> lk(mu_);
    return bad_;
  }

 private:
  struct Slot {
    std::vector<Item> items;
    std::vector<BadSample> bad;
    std::exception_ptr error;  // the batch's first error under BadSamplePolicy::fail
  };

  static LoaderOptions check(const LoaderOptions& o) {
    MSSPLACE_CHECK(o.queue >= 1 && o.workers >= 0, ValueError, "PrefetchLoader: queue ", o.queue, ", workers ", o.workers);
    return o;
  }

  Slot load_batch(std::size_t b) const {
    Slot s;
    const auto& ids = batches_[b];
    for (std::size_t j = 0; j < ids.size(); ++j) {
      Rng rng(mix_seed(opt_.seed, b, j));  // sample j of batch b
      try {
        s.items.push_back(load_(ids[j], rng));
      } catch (const Error& e) {
        if (opt_.on_bad == BadSamplePolicy::fail) {
          s.error = std::current_exception();
          break;
        }
        s.bad.push_back({ids[j], "", e.what()});
      } catch (...) {
        s.error = std::current_exception();
        break;
      }
    }
    return s;
  }

  LoadFn load_;
  std::vector<std::vector<index_t>> batches_;
  LoaderOptions opt_;
  mutable std::mutex mu_;
  std::vector<BadSample> bad_;
  Prefetcher<Slot> ahead_;  // last: its threads call load_batch, which reads the members above
};

/// A loader over any dataset with `PlaceSample get(index_t) const`; `transform`
/// (optional) augments each sample with its own Rng.
template <class Dataset>
PrefetchLoader<PlaceSample> make_place_loader(const Dataset& ds, std::vector<std::vector<index_t>> batches,
                                              LoaderOptions o = {},
                                              std::function<void(PlaceSample&, Rng&)> transform = {}) {
  return PrefetchLoader<PlaceSample>(
      [&ds, transform](index_t i, Rng& rng) {
        PlaceSample s = ds.get(i);
        if (transform) transform(s, rng);
        return s;
      },
      std::move(batches), o);
}

}  // namespace mssplace::data
