#pragma once
// The Trainer's remaining policy slots, each a concept with its default type
// (the miner, loss, batch-size and optimiser slots have theirs in
// mining/miner_concept.hpp, train/batch_size.hpp and train/optimizer_concept.hpp):
//   Distance      Tensor<T> matrix(const Tensor<T>& descriptors [B, D]) const -> [B, B], what the miner reads
//   PlaceMasks    BatchMasks operator()(const std::vector<Position>&) const    -> positive / negative pairs
//   Sampler       SampledEpoch epoch(const NeighbourIndex&, const SamplerRequest&) const -> the epoch's batches
//   Schedule      double lr(int epoch, double base_lr) const                   -> the learning rate of epoch (1-based)
//   TrainingTask  Batch load(rows, rng); Var<T> forward(ctx, batch); optional double validate(),
//                 Batch slice(batch, begin, end) (the multi-stage step)        -> the data and the model
// The checks are static_asserts in the Trainer (check_policies) so that a type
// missing a member is reported by the slot's name and the member it needs.
#include <concepts>
#include <type_traits>
#include <vector>

#include "mssplace/autograd/context.hpp"
#include "mssplace/core/concepts.hpp"
#include "mssplace/core/rng.hpp"
#include "mssplace/loss/distance.hpp"
#include "mssplace/mining/masks.hpp"
#include "mssplace/train/batch_sampler.hpp"

namespace mssplace {

// ---- distance -------------------------------------------------------------

/// The detached [B, B] distance matrix the miner reads.
template <class D, class T = float>
concept Distance = requires(const D& d, const Tensor<T>& x) {
  { d.matrix(x) } -> std::same_as<Tensor<T>>;
};
static_assert(Distance<EuclideanDistance> && Distance<EuclideanDistance, double>);

// ---- masks ----------------------------------------------------------------

/// Which pairs of a batch are positives and negatives, from their positions.
template <class M>
concept PlaceMasks = requires(const M& m, const std::vector<Position>& p) {
  { m(p) } -> std::same_as<BatchMasks>;
};

/// The reference's masks: positive 0 < d < 10 m, negative d > 50 m (mining/masks.hpp).
struct RadiusMasks {
  MaskOptions options{};
  BatchMasks operator()(const std::vector<Position>& p) const { return make_masks(p, options); }
};
static_assert(PlaceMasks<RadiusMasks>);

// ---- sampler --------------------------------------------------------------

/// What the trainer asks the sampler for at the start of an epoch.
struct SamplerRequest {
  index_t batch_size = 16;   ///< the batch-size policy's current size
  index_t max_batches = 0;   ///< at most this many batches (0 = no limit)
  std::uint64_t seed = 0;    ///< derived from (run seed, epoch): the epoch's batches depend only on these
};
/// One epoch of batches (dataset row indices) and how many the sampler dropped.
struct SampledEpoch {
  std::vector<std::vector<index_t>> batches;
  index_t skipped_batches = 0;
};

template <class S>
concept Sampler = requires(const S& s, const NeighbourIndex& index, const SamplerRequest& r) {
  { s.epoch(index, r) } -> std::same_as<SampledEpoch>;
};

/// The reference's sampler: batches of positive pairs (train/batch_sampler.hpp).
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
static_assert(Sampler<PairSampler>);

// ---- schedule -------------------------------------------------------------

/// The learning rate of epoch e (1-based) from the optimiser's initial rate.
template <class S>
concept Schedule = requires(const S& s, int epoch, double base_lr) {
  { s.lr(epoch, base_lr) } -> std::convertible_to<double>;
};

/// MultiStepLR: lr * gamma^(number of milestones < e), multiplied out step by step
/// (not pow(), so the rates are the same bits as every earlier run).
struct MultiStepSchedule {
  std::vector<int> milestones{40, 60};
  double gamma = 0.1;
  double lr(int e, double base_lr) const {
    double lr = base_lr;
    for (int m : milestones)
      if (e > m) lr *= gamma;
    return lr;
  }
};
static_assert(Schedule<MultiStepSchedule>);

// ---- the model and the task ----------------------------------------------

/// The trained model: its parameters are what the optimiser steps and the checkpoints hold.
template <class M>
concept TrainableModel = HasParameters<M>;

/// The batch type a task's load() returns.
template <class Task>
using task_batch_t = std::decay_t<decltype(std::declval<Task&>().load(std::declval<const std::vector<index_t>&>(),
                                                                       std::declval<Rng&>()))>;

template <class Task>
concept HasLoad = requires(Task& t, const std::vector<index_t>& rows, Rng& rng) { t.load(rows, rng); };

template <class Task, class T>
concept HasBatchForward = HasLoad<Task> && requires(Task& t, Context<T>& ctx, const task_batch_t<Task>& b) {
  { t.forward(ctx, b) } -> std::same_as<Var<T>>;
};

/// What fit() trains on: rows -> a batch (augmented from rng), a batch -> descriptors [B, D].
template <class Task, class T = float>
concept TrainingTask = HasLoad<Task> && HasBatchForward<Task, T>;

namespace detail {
/// Whether the task validates: a `validate` member function, or a std::function that is set.
template <class Task>
bool task_validates(const Task& t) {
  if constexpr (requires { static_cast<bool>(t.validate); }) return static_cast<bool>(t.validate);
  else return requires(Task& m) { m.validate(); };
}
template <class Task>
bool task_slices(const Task& t) {
  if constexpr (requires { static_cast<bool>(t.slice); }) return static_cast<bool>(t.slice);
  else return requires(Task& m, const task_batch_t<Task>& b) { m.slice(b, index_t{0}, index_t{1}); };
}

/// The optimiser's scalar: T of Opt<T> (optim::Adam<double>), else float.
template <class O>
struct optimizer_scalar {
  using type = float;
};
template <template <class> class O, class T>
  requires std::is_floating_point_v<T>
struct optimizer_scalar<O<T>> {
  using type = T;
};
}  // namespace detail

template <class O>
using optimizer_scalar_t = typename detail::optimizer_scalar<O>::type;

}  // namespace mssplace
