#pragma once
// A task: everything one modality needs to be trained and described, as one
// compile-time type (what the recipes and the CLI dispatch over instead of a
// hand-made variant):
//   struct MyTask {
//     static constexpr std::string_view name = "mine";       // the --modality name
//     static constexpr std::array<std::string_view, 0> aliases{};  // other accepted names (optional)
//     using Model = ...;                                     // the branch (a module with visit_parameters)
//     static constexpr index_t dim = 256;                    // its descriptor size
//     static constexpr index_t default_chunk = 128;          // multi-stage step above this batch (0 = never)
//     static constexpr FileKind files = FileKind::images;    // raw files `describe` can read (none, clouds, images)
//     Model model;
//     MyTask(const TaskSettings&, Rng& init);                // the model initialised from init
//     static void select(data::PlaceDatasetOptions&);        // what to load
//     data::PlaceSample load(const data::PlaceDataset&, index_t row, Rng&, bool augment) const;  // + augmentation
//     Var<float> forward(Context<float>&, const data::PlaceBatch&);  // batch -> the model's input -> [B, dim]
//     void run_config(io::RunConfig&, const data::PlaceDataset& train) const;  // its part of the weights' config
//   };
// The rows come from a data::PlaceDataset unless the task names another source:
//   using Source = BevFrames;   // then load() and run_config() take a `const Source&`, and select() is not needed;
// the recipe opens such a source (app/mssplace_app/recipes/: open_task_splits, validate_split, source_fingerprint
// for that type) and everything else (batches, the trainer, resume, ranks, describe) is the same generic path.
// Optional members: void augment_batch(data::PlaceBatch&, Rng&) const (after collation),
// void prepare(const TaskPrepare&) (fit what the model needs before training: TF-IDF),
// void load_extra(const std::string& weights, const std::string& override_path) (describe),
// data::PlaceSample read_file(const std::string& path, data::CloudFormat) const (raw files).
// A registry is a TaskList<...>; with_task(list, name, f) calls f(std::type_identity<Task>{}).
#include <array>
#include <concepts>
#include <optional>
#include <string>
#include <string_view>
#include <tuple>
#include <type_traits>
#include <vector>

#include "mssplace/autograd/context.hpp"
#include "mssplace/contracts/layer.hpp"
#include "mssplace/core/error.hpp"
#include "mssplace/core/rng.hpp"
#include "mssplace/data/augment_bev.hpp"
#include "mssplace/data/cloud_io.hpp"
#include "mssplace/data/place_dataset.hpp"
#include "mssplace/data/sample.hpp"
#include "mssplace/io/run_config.hpp"

namespace mssplace {

/// The raw files a task's model can describe one by one.
enum class FileKind { none, clouds, images };

/// How a BEV image becomes the network's input (task/bev.hpp: bev_input).
struct BevInputOptions {
  int pool = 1;                        ///< average pool x pool pixel blocks before the network (1 = full resolution)
  int polar_rings = 0, polar_sectors = 0;  ///< > 0: resample to rings x sectors about the centre instead (pool unused)
  int rotations = 1;  ///< R > 1: the trunk sees the Cartesian input turned by 360 / R degree steps (RotationMax)
  int polar_wrap = 0;  ///< polar: sectors wrapped around each side of the trunk's input, so it sees a circle (CircularWrap);
                       ///< < 0: automatic (task/bev.hpp: resolve_polar_wrap)
  bool polar() const { return polar_rings > 0 && polar_sectors > 0; }
};

/// What a task is built from (the recipe's configuration, the weights' stored one in describe).
struct TaskSettings {
  std::vector<std::string> cameras{"stereo_centre"};
  double voxel = 0.01;           ///< LiDAR quantisation step
  index_t text_components = 128; ///< TF-IDF + PCA components
  BevInputOptions bev_input{};   ///< bev: the network's input
  data::BevAugmentOptions bev_augment{};  ///< bev: the train split's augmentations
};

namespace detail {
template <class T>
struct task_source {
  using type = data::PlaceDataset;
};
template <class T>
  requires requires { typename T::Source; }
struct task_source<T> {
  using type = typename T::Source;
};
}  // namespace detail

/// Where a task's rows come from: T::Source, or data::PlaceDataset when T names none.
template <class T>
using task_source_t = typename detail::task_source<T>::type;

/// Whether T reads an OpenPlaceRecognition-layout dataset (and so says what of it to load with select()).
template <class T>
inline constexpr bool reads_place_dataset = std::is_same_v<task_source_t<T>, data::PlaceDataset>;

/// What prepare() gets: the training split, where the run writes, and the run it resumes.
struct TaskPrepare {
  const data::PlaceDataset& train;
  std::string out_dir;  ///< "" = nowhere
  std::string resume;   ///< checkpoint prefix ("" = a fresh run)
  bool writes = true;   ///< this process writes files (rank 0)
};

template <class T>
concept TaskNamed = requires {
  { T::name } -> std::convertible_to<std::string_view>;
};
template <class T>
concept TaskModel = requires { typename T::Model; } && HasParameters<typename T::Model>;
template <class T>
concept TaskDims = requires {
  { T::dim } -> std::convertible_to<index_t>;
  { T::default_chunk } -> std::convertible_to<index_t>;
  { T::files } -> std::convertible_to<FileKind>;
};
template <class T>
concept TaskSelects = !reads_place_dataset<T> || requires(data::PlaceDatasetOptions& o) { T::select(o); };
template <class T>
concept TaskLoads = TaskSelects<T> && requires(const T& t, const task_source_t<T>& src, Rng& rng) {
  { t.load(src, index_t{0}, rng, true) } -> std::same_as<data::PlaceSample>;
};
template <class T>
concept TaskForward = requires(T& t, Context<float>& ctx, const data::PlaceBatch& b) {
  { t.forward(ctx, b) } -> std::same_as<Var<float>>;
};
template <class T>
concept TaskRunConfig = requires(const T& t, io::RunConfig& rc, const task_source_t<T>& src) { t.run_config(rc, src); };

/// A modality of the unimodal recipe (the requirements above, one concept each).
template <class T>
concept Task = TaskNamed<T> && TaskModel<T> && TaskDims<T> && TaskLoads<T> && TaskForward<T> && TaskRunConfig<T> &&
               std::constructible_from<T, const TaskSettings&, Rng&>;

/// Checks T with a message naming what is missing.
template <class T>
constexpr bool check_task() {
  static_assert(TaskNamed<T>, "task: needs `static constexpr std::string_view name` (its --modality name)");
  static_assert(TaskModel<T>, "task: needs `using Model = ...;`, a module with visit_parameters");
  static_assert(TaskDims<T>, "task: needs `static constexpr index_t dim, default_chunk` and `static constexpr FileKind files`");
  static_assert(TaskSelects<T>, "task: reading a data::PlaceDataset, it needs `static void select(data::PlaceDatasetOptions&)` "
                                "(or name another source: `using Source = ...;`)");
  static_assert(TaskLoads<T>, "task: needs `data::PlaceSample load(const Source&, index_t row, Rng&, bool augment) const` "
                              "(Source: T::Source, or data::PlaceDataset)");
  static_assert(TaskForward<T>, "task: needs `Var<float> forward(Context<float>&, const data::PlaceBatch&)`");
  static_assert(TaskRunConfig<T>, "task: needs `void run_config(io::RunConfig&, const Source& train) const`");
  static_assert(std::constructible_from<T, const TaskSettings&, Rng&>, "task: needs a constructor (const TaskSettings&, Rng&)");
  return true;
}

/// The rows a run trains on and those it validates on (the task's source; the validation may be another type).
template <class Train, class Val = Train>
struct TaskSplits {
  Train train;
  Val val;
};

/// Whether `s` names T (its name or one of its aliases).
template <class T>
bool task_accepts(std::string_view s) {
  if (s == T::name) return true;
  if constexpr (requires { T::aliases; })
    for (std::string_view a : T::aliases)
      if (s == a) return true;
  return false;
}

/// A registry: the task types a recipe or command can dispatch to, in order.
template <class... Ts>
struct TaskList {
  static_assert((check_task<Ts>() && ...));
  /// The same list with more tasks registered after these.
  template <class... More>
  using with = TaskList<Ts..., More...>;
};

/// Every name (and alias) the list accepts, in order.
template <class... Ts>
std::vector<std::string> task_names(TaskList<Ts...>, bool aliases = true) {
  std::vector<std::string> out;
  auto add = [&]<class T>(std::type_identity<T>) {
    out.emplace_back(T::name);
    if constexpr (requires { T::aliases; })
      if (aliases)
        for (std::string_view a : T::aliases) out.emplace_back(a);
  };
  (add(std::type_identity<Ts>{}), ...);
  return out;
}

template <class... Ts>
[[noreturn]] void fail_unknown_task(TaskList<Ts...> list, std::string_view name) {
  const auto all = task_names(list, false);
  std::string names;  // "a, b, c or d", as the message always read
  for (std::size_t i = 0; i < all.size(); ++i) names += (i == 0 ? "" : i + 1 == all.size() ? " or " : ", ") + all[i];
  fail<ValueError>("unknown modality '", name, "' (expected ", names, ")");
}

/// Calls f(std::type_identity<T>{}) with the task that `name` names; ValueError listing the names otherwise.
template <class... Ts, class F>
auto with_task(TaskList<Ts...> list, std::string_view name, F&& f) {  // by value: r is a local
  using R = decltype(f(std::type_identity<std::tuple_element_t<0, std::tuple<Ts...>>>{}));
  if constexpr (std::is_void_v<R>) {
    bool found = false;
    ((!found && task_accepts<Ts>(name) ? (found = true, f(std::type_identity<Ts>{}), 0) : 0), ...);
    if (!found) fail_unknown_task(list, name);
  } else {
    std::optional<R> r;
    ((!r && task_accepts<Ts>(name) ? (r.emplace(f(std::type_identity<Ts>{})), 0) : 0), ...);
    if (!r) fail_unknown_task(list, name);
    return std::move(*r);
  }
}

}  // namespace mssplace
