#pragma once
// The unimodal recipe: trains one MSSPlace branch on an OpenPlaceRecognition-
// layout dataset (reference §8.1: the paper trains each branch alone and
// concatenates them afterwards). The modality is a task type (include/mssplace/task/):
// which model, what to load and how to augment it, how a batch becomes the model's
// input, its descriptor size and its part of the weights' configuration.
// train_unimodal<Tasks>(c) picks the task c.modality names from the registry
// `Tasks` (BuiltinTasks: lidar, image, semantic, text, bev, bev-netvlad; add yours
// with BuiltinTasks::with<MyTask>). Per epoch the descriptors of the validation split
// are computed and AR@1 is evaluated with the OpenPlaceRecognition protocol
// (eval/recall.hpp); best and last checkpoints go to out_dir (weights with PyTorch
// names; the text branch also writes out_dir/tfidf.safetensors).
// A task reads a data::PlaceDataset unless it names another Source (task/task.hpp);
// for such a source the recipe calls open_task_splits, source_positions,
// source_fingerprint, has_validation and validate_split, found by argument-dependent
// lookup (BevFrames: recipes/bev_source.hpp, with BEVPlace's held-out protocol).
#include <cmath>
#include <filesystem>
#include <functional>
#include <type_traits>
#include <string>
#include <vector>

#include "mssplace/data/batch_slice.hpp"
#include "mssplace/data/nclt.hpp"
#include "mssplace/data/oxford.hpp"
#include "mssplace/eval/recall.hpp"
#include "mssplace/io/run_config.hpp"
#include "mssplace/optim/adam.hpp"
#include "mssplace/task/registry.hpp"
#include "mssplace/train/trainer.hpp"
#include "mssplace_app/recipes/bev_source.hpp"

namespace mssplace {

struct UnimodalConfig {
  std::string modality = "lidar";                  ///< a task's name (or alias) in the registry
  std::string root;                                ///< dataset root (train.csv, test.csv, tracks)
  std::string dataset = "oxford";                  ///< layout of root: oxford or nclt; bev: kitti-bev or kitti
  std::vector<std::string> cameras{"stereo_centre"};
  std::string val_subset = "test";                 ///< split evaluated after every epoch (the reference selects on test)
  double voxel = 0.01;
  int epochs = 40;
  std::vector<int> milestones{40, 60};
  double lr = 1e-3, weight_decay = 1e-4;
  index_t batch_size = 16, batch_limit = 128;
  bool dynamic_batch = true;
  bool augment = true;
  std::uint64_t seed = 3121999;
  std::string out_dir;
  std::string init_weights;                        ///< image: trunk initialisation (e.g. converted ImageNet resnet18)
  index_t text_components = 128;
  index_t eval_batch = 32;
  index_t max_batches_per_epoch = 0;
  bool progress = true;
  ProgressSink* progress_sink = nullptr;            ///< where epoch progress goes (the CLI passes its terminal bar)
  int validate_every = 1;                          ///< validation AR@1 every k epochs (and after the last)
  std::string resume;                              ///< checkpoint prefix (OUT/last) to continue from
  index_t chunk = 0;                               ///< multi-stage step above this many samples per rank (0 = never)
  index_t checkpoint_every = 0;                    ///< mid-epoch checkpoints every k batches (0 = epoch ends only)
  int prefetch = 1;                                ///< batches loaded ahead on a background thread (0 = none)
  Collective* collective = nullptr;                ///< data-parallel ranks (nullptr: one process)
  // kitti-bev (the bev tasks; recipes/bev.hpp's BevTrainConfig has the bev recipe's defaults)
  std::vector<std::string> sequences{"02", "05", "06"};  ///< the sequences that train and (held out) validate
  bool hold_out_queries = true;                    ///< leave each sequence's protocol queries out for validation
  index_t holdout_block = 0;                       ///< > 0: hold out every other block of this many query frames
  index_t val_stride = 3, frame_stride = 2;        ///< validate on every k-th held-out frame; train on every k-th frame
  BevInputOptions bev_input{};                     ///< the network's input
  data::BevAugmentOptions bev_augment{};           ///< the train split's augmentations

  TaskSettings task_settings() const { return {cameras, voxel, text_components, bev_input, bev_augment}; }
};

struct UnimodalResult {
  double best_val_ar_at_1 = -1;
  int epochs = 0;
  index_t dim = 0;
  std::string best_weights, last_weights;
  std::vector<EpochLog> history;
  Tensor<float> best_val_descriptors;  ///< [N, D] of the validation split at the best epoch (saves a re-run)
};

inline std::vector<Position> source_positions(const data::PlaceDataset& ds) {
  const Tensor<double> u = ds.utms();
  std::vector<Position> p;
  for (index_t i = 0; i < ds.size(); ++i) p.push_back({u.at(i, 0), u.at(i, 1)});
  return p;
}

namespace detail {

inline std::vector<eval::Place> places_of(const data::PlaceDataset& ds) {
  std::vector<eval::Place> out;
  const Tensor<double> u = ds.utms();
  for (index_t i = 0; i < ds.size(); ++i) {
    const auto s = ds.row(i);
    out.push_back({s.track, u.at(i, 0), u.at(i, 1), s.in_query});
  }
  return out;
}

}  // namespace detail

/// One batch of the task's modality, augmented (train) or not (eval).
template <Task Tk>
data::PlaceBatch load_batch(const Tk& task, const task_source_t<Tk>& ds, const std::vector<index_t>& rows, Rng& rng,
                            bool augment) {
  std::vector<data::PlaceSample> samples;
  samples.reserve(rows.size());
  for (index_t i : rows) samples.push_back(task.load(ds, i, rng, augment));
  auto b = data::collate(samples);
  if constexpr (requires { task.augment_batch(b, rng); })
    if (augment) task.augment_batch(b, rng);
  return b;
}

template <class Tasks = BuiltinTasks>
data::PlaceDatasetOptions dataset_options(const UnimodalConfig& c, const std::string& subset) {
  data::PlaceDatasetOptions o;
  o.subset = subset;
  o.cameras = c.cameras;
  o.clouds = o.images = o.masks = o.texts = false;
  with_task(Tasks{}, c.modality, [&]<class Tk>(std::type_identity<Tk>) {
    if constexpr (reads_place_dataset<Tk>) Tk::select(o);
  });
  return o;
}

/// The split `subset` of the dataset at c.root in c.dataset's layout (oxford or nclt).
template <class Tasks = BuiltinTasks>
data::PlaceDataset open_dataset(const UnimodalConfig& c, const std::string& subset) {
  if (c.dataset == "nclt") return data::open_nclt(c.root, dataset_options<Tasks>(c, subset));
  MSSPLACE_CHECK(c.dataset == "oxford", ValueError, "unknown dataset '", c.dataset, "' for ", c.modality,
                 " training (expected oxford or nclt)");
  return data::open_oxford(c.root, dataset_options<Tasks>(c, subset), 0);
}

/// Descriptors [N, D] of rows [begin, end) of ds (eval mode, no augmentation, no tape).
template <Task Tk>
Tensor<float> describe_rows(Tk& task, const task_source_t<Tk>& ds, index_t begin, index_t end, index_t batch) {
  return eval::compute_descriptors(end - begin, [&](index_t b, index_t e) {
    std::vector<index_t> rows;
    for (index_t i = begin + b; i < begin + e; ++i) rows.push_back(i);
    Rng rng(0);
    auto pb = load_batch(task, ds, rows, rng, false);
    Context<float> ctx(Mode::eval);
    NoGradGuard<float> ng(ctx);
    return task.forward(ctx, pb).value().clone();
  }, batch);
}

/// Descriptors [N, D] of every row of ds.
template <Task Tk>
Tensor<float> describe(Tk& task, const task_source_t<Tk>& ds, index_t batch = 32) {
  return describe_rows(task, ds, 0, ds.size(), batch);
}

/// describe() with the rows split over the ranks and the descriptors gathered (every rank gets all of them).
template <Task Tk>
Tensor<float> describe_sharded(Tk& task, const task_source_t<Tk>& ds, index_t batch, Collective& comm) {
  if (comm.size() == 1) return describe(task, ds, batch);
  const Slice mine = rank_slice(ds.size(), comm.size(), comm.rank());
  Tensor<float> local = describe_rows(task, ds, mine.begin, mine.end, batch);
  std::vector<index_t> counts;
  for (int r = 0; r < comm.size(); ++r) counts.push_back(rank_slice(ds.size(), comm.size(), r).size());
  Tensor<float> all({ds.size(), Tk::dim});
  MSSPLACE_CHECK(local.numel() == mine.size() * Tk::dim, ShapeError, "describe_sharded: rank ", comm.rank(),
                 " computed ", local.shape().str(), " descriptors for ", mine.size(), " rows");
  comm.allgather_rows(local.data(), all.data(), counts, Tk::dim);
  return all;
}

/// The configuration written into the branch's weights (describe / eval / infer read it back).
template <Task Tk>
io::RunConfig run_config(const Tk& task, const UnimodalConfig& c, const task_source_t<Tk>& train_ds) {
  io::RunConfig r;
  r.modality = std::string(Tk::name);
  r.dataset = c.dataset.empty() ? "oxford" : c.dataset;
  r.protocol = "opr-ar@n (val split '" + c.val_subset + "', 25 m)";
  task.run_config(r, train_ds);
  return r;
}

/// The rows of a dataset split, as the ranks' hash sees them.
inline std::string source_fingerprint(const data::PlaceDataset& ds) {
  std::string s;
  for (index_t i = 0; i < ds.size(); ++i) {
    const auto& r = ds.row(i);
    s += "|" + r.track + "," + r.cloud_path + "," + std::to_string(r.northing) + "," + std::to_string(r.easting);
    for (const auto& [cam, ts] : r.image_ts) s += "," + cam + "=" + ts;
  }
  return s;
}

/// A hash of everything that must be the same on every rank of a run: the
/// configuration (less the resume prefix and the communicator) and the rows of both splits.
template <Task Tk, class Train, class Val>
std::uint64_t run_hash(const UnimodalConfig& c, const Train& train, const Val& val) {
  std::string s = std::string(Tk::name) + "|" + c.root + "|" + c.val_subset;
  for (const auto& cam : c.cameras) s += "|" + cam;
  for (double v : {c.voxel, c.lr, c.weight_decay, static_cast<double>(c.epochs), static_cast<double>(c.batch_size),
                   static_cast<double>(c.batch_limit), static_cast<double>(c.dynamic_batch), static_cast<double>(c.augment),
                   static_cast<double>(c.seed), static_cast<double>(c.max_batches_per_epoch), static_cast<double>(c.chunk),
                   static_cast<double>(c.validate_every), static_cast<double>(c.text_components)})
    s += "|" + std::to_string(v);
  for (int m : c.milestones) s += "|m" + std::to_string(m);
  if constexpr (!reads_place_dataset<Tk>) {  // the bev source's own settings
    s += "|d" + c.dataset;
    for (const auto& q : c.sequences) s += "|s" + q;
    for (double v : {static_cast<double>(c.hold_out_queries), static_cast<double>(c.holdout_block), static_cast<double>(c.val_stride),
                     static_cast<double>(c.frame_stride), static_cast<double>(c.bev_input.pool),
                     static_cast<double>(c.bev_input.polar_rings), static_cast<double>(c.bev_input.polar_sectors),
                     static_cast<double>(c.bev_input.rotations), static_cast<double>(c.bev_input.polar_wrap),
                     c.bev_augment.rotation_deg, c.bev_augment.shift_px, c.bev_augment.dropout})
      s += "|" + std::to_string(v);
  }
  return run_hash_of(s + source_fingerprint(train) + source_fingerprint(val));
}

/// The training and validation splits of the task's source.
template <Task Tk>
auto open_splits(const UnimodalConfig& c) {
  if constexpr (reads_place_dataset<Tk>)
    return TaskSplits<data::PlaceDataset>{open_dataset<TaskList<Tk>>(c, "train"), open_dataset<TaskList<Tk>>(c, c.val_subset)};
  else
    return open_task_splits(std::type_identity<task_source_t<Tk>>{}, c);
}

inline bool has_validation(const data::PlaceDataset&) { return true; }

/// What the Trainer trains on: a task bound to the training split (a TrainingTask).
template <Task Tk>
struct UnimodalTraining {
  Tk& task;
  const task_source_t<Tk>& train;
  bool augment = true;
  data::PlaceBatch load(const std::vector<index_t>& rows, Rng& rng) { return load_batch(task, train, rows, rng, augment); }
  Var<float> forward(Context<float>& ctx, const data::PlaceBatch& b) { return task.forward(ctx, b); }
  data::PlaceBatch slice(const data::PlaceBatch& b, index_t begin, index_t end) { return data::slice_batch(b, begin, end); }
  std::function<double()> validate;
};

/// Trains the branch of task Tk; returns the best validation AR@1 and where the checkpoints are.
/// AR@1 of the validation split with the OpenPlaceRecognition protocol (descriptors sharded over the ranks);
/// keeps the descriptors of the best epoch in r.
template <Task Tk>
double validate_split(Tk& task, const data::PlaceDataset& val, const UnimodalConfig& c, UnimodalResult& r) {
  Tensor<float> d = describe_sharded(task, val, c.eval_batch, c.collective ? *c.collective : local_collective());
  const double ar = eval::evaluate(detail::places_of(val), d).ar_at(1);
  // The trainer keeps `best` on a strict improvement; keep that epoch's descriptors the same way.
  if (ar > r.best_val_ar_at_1) r.best_val_ar_at_1 = ar, r.best_val_descriptors = std::move(d);
  return ar;
}

/// Trains the branch of task Tk; returns the best validation AR@1 and where the checkpoints are.
template <Task Tk>
UnimodalResult train_task(const UnimodalConfig& c) {
  const auto splits = open_splits<Tk>(c);
  const auto& train_ds = splits.train;
  const std::uint64_t hash = run_hash<Tk>(c, splits.train, splits.val);
  io::RunConfig::register_modality(std::string(Tk::name));
  if (c.collective) check_ranks_agree(*c.collective, hash);  // before anything is written
  Rng init(c.seed);
  Tk task(c.task_settings(), init);
  if (std::is_same_v<Tk, ImageTask> && !c.init_weights.empty())
    fail<ValueError>("train: --init-weights for the image trunk: convert the checkpoint first (tools/convert_checkpoint.py) and pass it through ImageBranch options");
  if constexpr (requires { task.prepare(std::declval<const TaskPrepare&>()); })
    task.prepare(TaskPrepare{train_ds, c.out_dir, c.resume, !c.collective || c.collective->rank() == 0});
  optim::Adam<float> adam(task.model, {.lr = c.lr, .weight_decay = c.weight_decay});
  UnimodalTraining<Tk> training{task, train_ds, c.augment, {}};
  UnimodalResult r;
  if (has_validation(splits.val)) training.validate = [&]() { return validate_split(task, splits.val, c, r); };
  TrainerOptions to{.epochs = c.epochs, .milestones = c.milestones, .seed = c.seed, .out_dir = c.out_dir,
                    .progress = c.progress, .progress_sink = c.progress_sink, .max_batches_per_epoch = c.max_batches_per_epoch,
                    .label = std::string(Tk::name), .validate_every = c.validate_every,
                    .metadata = {{io::RunConfig::metadata_key, run_config(task, c, train_ds).to_json().dump()}},
                    .chunk = c.chunk, .checkpoint_every = c.checkpoint_every, .collective = c.collective,
                    .run_hash = hash, .prefetch = c.prefetch};
  with_batch_size_policy(c.dynamic_batch, c.batch_size, c.batch_limit, [&](auto bs) {
    Trainer trainer(task.model, adam, bs, BatchHardMiner{}, TripletMarginLoss<>{}, to);
    if (!c.resume.empty()) trainer.resume(c.resume);
    trainer.fit(source_positions(train_ds), training);
    // a resumed run's best may predate this process: then there are no matching descriptors
    if (r.best_val_ar_at_1 != trainer.best_val()) r.best_val_descriptors = Tensor<float>();
    r.best_val_ar_at_1 = trainer.best_val();
    r.epochs = trainer.epoch();
    r.history = trainer.history();
  });
  r.dim = Tk::dim;
  if (!c.out_dir.empty()) {
    r.best_weights = c.out_dir + "/best.safetensors";
    r.last_weights = c.out_dir + "/last.safetensors";
  }
  return r;
}

/// Trains the branch of the task in `Tasks` that c.modality names.
template <class Tasks = BuiltinTasks>
UnimodalResult train_unimodal(const UnimodalConfig& c) {
  return with_task(Tasks{}, c.modality, [&]<class Tk>(std::type_identity<Tk>) { return train_task<Tk>(c); });
}

}  // namespace mssplace
