#pragma once
// What the Trainer needs beyond the policies of contracts/metric_learning.hpp: the
// default masks policy, and what fit() trains on and with which model:
//   TrainingTask  Batch load(rows, rng); Var<T> forward(ctx, batch); optional double validate(),
//                 Batch slice(batch, begin, end) (the multi-stage step)
//   TrainableModel  visit_parameters (what the optimiser steps and the checkpoints hold)
// Each has a check_<name>() whose static_asserts say what a type lacks (the Trainer
// calls these, as it calls the contracts' checks for its policies).
#include <concepts>
#include <type_traits>
#include <vector>

#include "mssplace/autograd/context.hpp"
#include "mssplace/contracts/layer.hpp"
#include "mssplace/contracts/metric_learning.hpp"
#include "mssplace/core/rng.hpp"
#include "mssplace/mining/masks.hpp"

namespace mssplace {

// ---- masks ----------------------------------------------------------------

/// The reference's masks: positive 0 < d < 10 m, negative d > 50 m (mining/masks.hpp).
struct RadiusMasks {
  MaskOptions options{};
  BatchMasks operator()(const std::vector<Position>& p) const { return make_masks(p, options); }
};
static_assert(check_place_masks<RadiusMasks>());

// ---- the model and the task ----------------------------------------------

/// The trained model: its parameters are what the optimiser steps and the checkpoints hold.
template <class M>
concept TrainableModel = HasParameters<M>;
template <class M>
constexpr bool check_trainable_model() {
  static_assert(TrainableModel<M>, "Trainer: the model needs `template <class V> void visit_parameters(V& v)` "
                                   "calling v(name, Param<T>&) for each parameter");
  return TrainableModel<M>;
}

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
template <class Task, class T = float>
constexpr bool check_training_task() {
  static_assert(HasLoad<Task>, "Trainer::fit: the task needs `Batch load(const std::vector<index_t>& rows, Rng& rng)` "
                               "(the rows' batch, augmentations drawn from rng)");
  static_assert(HasBatchForward<Task, T>, "Trainer::fit: the task needs `Var<T> forward(Context<T>& ctx, const Batch& batch)` "
                                          "(descriptors [B, D] of the batch load() returned, T the trainer's scalar)");
  return TrainingTask<Task, T>;
}

namespace detail {
template <class>
inline constexpr bool always_false = false;  ///< a static_assert that fires only when its template is instantiated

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
