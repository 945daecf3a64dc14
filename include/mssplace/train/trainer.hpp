#pragma once
// Trainer: the OpenPlaceRecognition unimodal training loop (reference §8):
// per epoch, batches of positive pairs from the BatchSampler; per batch,
// forward -> detached distances -> miner -> triplet loss -> backward ->
// optimiser step; after the epoch the batch-size policy sees the epoch mean
// of the non-zero rate, the MultiStep schedule steps, validation AR@1 is
// computed, `last` is saved and `best` when AR@1 improved.
//
// Determinism and resume: every random draw of epoch e (the sampler's shuffle,
// augmentations, dropout) comes from generators seeded by (seed, e, batch), so
// the run state is exactly: weights, optimiser moments, batch size, best AR@1,
// the epoch number and the batches done in the epoch in progress (with the
// epoch's partial sums). Those are what a checkpoint holds (train/checkpoint.hpp:
// one atomic file; written after every epoch and every `checkpoint_every`
// batches), and resuming continues the same run bit for bit.
//
// Large batches and several processes: when the batch exceeds `chunk`, or the
// run has several ranks (`collective`), the step is the multi-stage step
// (train/multistage_step.hpp); otherwise the whole batch goes on one tape.
// Only rank 0 writes logs and checkpoints and reports progress (to the host's
// ProgressSink, util/progress.hpp: the library prints nothing itself).
//
// Policies: every slot is a template parameter with the reference's default
// (docs/policies.md): optimiser, batch size, miner, loss, distance, masks,
// sampler, schedule and the scalar type (the optimiser's, float by default).
// The task (what fit() trains on) is any TrainingTask: TrainingHooks (a struct
// of std::function) or a type with load / forward / validate / slice members.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "mssplace/contracts/metric_learning.hpp"
#include "mssplace/data/prefetch.hpp"
#include "mssplace/io/state_dict.hpp"
#include "mssplace/loss/triplet_margin.hpp"
#include "mssplace/mining/batch_hard.hpp"
#include "mssplace/optim/schedule.hpp"
#include "mssplace/train/batch_sampler.hpp"
#include "mssplace/train/batch_size.hpp"
#include "mssplace/train/checkpoint.hpp"
#include "mssplace/train/collective.hpp"
#include "mssplace/train/multistage_step.hpp"
#include "mssplace/train/optimizer_concept.hpp"
#include "mssplace/train/policies.hpp"
#include "mssplace/util/progress.hpp"

namespace mssplace {

struct TrainerOptions {
  int epochs = 80;
  std::vector<int> milestones{40, 60};  ///< the default schedule (optim::MultiStepLR): lr *= gamma after these epochs
  double gamma = 0.1;                   ///< (a schedule given to the Trainer replaces both)
  std::uint64_t seed = 3121999;
  std::string out_dir;                  ///< where log.jsonl, best/last checkpoints go ("" = nowhere)
  bool progress = true;                 ///< report to progress_sink (false: silence it)
  ProgressSink* progress_sink = nullptr; ///< where rank 0 reports epoch progress (nullptr: nowhere; the CLI's terminal bar)
  index_t max_batches_per_epoch = 0;    ///< 0 = all
  std::string label = "train";
  int validate_every = 1;               ///< validate every k epochs (and always after the last one)
  std::map<std::string, std::string> metadata;  ///< extra safetensors metadata of every weights file (e.g. the run's config)
  index_t chunk = 0;                    ///< multi-stage step when the batch (or a rank's slice) exceeds this (0 = never)
  index_t checkpoint_every = 0;         ///< also checkpoint after every k batches of an epoch (0 = epoch ends only)
  Collective* collective = nullptr;     ///< the ranks of a data-parallel run (nullptr: one process)
  std::uint64_t run_hash = 0;           ///< hash of the configuration and data; must agree on every rank
  int prefetch = 0;                     ///< batches loaded ahead on a background thread (0: each in its step)
};

/// One epoch's line of log.jsonl.
struct EpochLog {
  int epoch = 0;
  double loss = 0, non_zero_rate = 0, lr = 0, val_ar_at_1 = -1, seconds = 0;
  index_t batch_size = 0, batches = 0;
  index_t skipped_batches = 0;  ///< batches the sampler dropped: no anchor with both a positive and a negative
  double mean_pos_dist = 0, mean_neg_dist = 0;
  double comm_seconds = 0;  ///< of `seconds`, spent in collective calls (data-parallel runs)
  nlohmann::json json() const {
    return {{"comm_seconds", comm_seconds}, {"epoch", epoch}, {"loss", loss}, {"non_zero_rate", non_zero_rate}, {"batch_size", batch_size},
            {"lr", lr}, {"val_ar_at_1", val_ar_at_1}, {"batches", batches}, {"skipped_batches", skipped_batches}, {"seconds", seconds},
            {"mean_pos_dist", mean_pos_dist}, {"mean_neg_dist", mean_neg_dist}};
  }
};

/// What the trainer needs from the task: how to load a batch (with the
/// augmentations of the train split, drawing from `rng`), how to compute its
/// descriptors [B, D] with the model and how to take rows of it. With several
/// ranks, validate() is called on every rank at the same time (it may shard).
template <class Batch, class T = float>
struct TrainingHooks {
  std::function<Batch(const std::vector<index_t>& rows, Rng& rng)> load;
  std::function<Var<T>(Context<T>& ctx, const Batch& batch)> forward;
  std::function<double()> validate;  ///< AR@1 in [0, 1] of the current model (eval mode); may be empty
  /// Rows [begin, end) of a loaded batch: needed by the multi-stage step (chunks, ranks); may be empty otherwise.
  std::function<Batch(const Batch& batch, index_t begin, index_t end)> slice;
};

template <class Model, class Opt, class BS = DynamicBatchSize, class MinerT = BatchHardMiner,
          class Loss = TripletMarginLoss<>, class Dist = EuclideanDistance, class Masks = RadiusMasks,
          class SamplerT = PairSampler, class Sched = optim::MultiStepLR, class T = optimizer_scalar_t<Opt>>
class Trainer {
  // One check per slot: the contracts' check_<name>() (contracts/metric_learning.hpp, train/policies.hpp) say what a
  // type lacks, requirement by requirement (docs/policies.md shows a minimal one of each).
  static_assert(check_trainable_model<Model>());
  static_assert(check_optimizer<Opt>());
  static_assert(check_batch_size_policy<BS>());
  static_assert(check_miner<MinerT>());
  static_assert(check_triplet_loss<Loss>());
  static_assert(check_distance_matrix<Dist>());  // the trainer reads only the detached matrix
  static_assert(check_place_masks<Masks>());
  static_assert(check_sampler<SamplerT>());
  static_assert(check_schedule<Sched>());
  static_assert(std::is_floating_point_v<T>, "Trainer: the scalar type must be float or double");

 public:
  using scalar_type = T;

  /// The default distance, masks and sampler; the schedule from o.milestones and o.gamma when it is optim::MultiStepLR.
  Trainer(Model& model, Opt& opt, BS bs = {}, MinerT miner = {}, Loss loss = {}, TrainerOptions o = {})
      : Trainer(model, opt, bs, miner, loss, o, Dist{}, Masks{}, SamplerT{}, default_schedule(o)) {}
  /// Every policy given.
  Trainer(Model& model, Opt& opt, BS bs, MinerT miner, Loss loss, TrainerOptions o, Dist dist, Masks masks,
          SamplerT sampler, Sched schedule)
      : model_(model), opt_(opt), bs_policy_(bs), miner_(miner), loss_(loss), dist_(dist), masks_(masks),
        sampler_(sampler), schedule_(schedule), o_(o) {
    pos_.base_lr = opt.lr();
    pos_.batch_size = bs_policy_.initial();
  }

  const TrainerOptions& options() const { return o_; }
  int epoch() const { return pos_.epoch; }
  /// Batches done in the epoch in progress (a mid-epoch checkpoint's position; 0 between epochs).
  index_t step_in_epoch() const { return pos_.step; }
  index_t batch_size() const { return pos_.batch_size; }
  double best_val() const { return pos_.best_val; }
  const std::vector<EpochLog>& history() const { return history_; }
  Collective& comm() const { return o_.collective ? *o_.collective : local_collective(); }
  bool writes() const { return !o_.out_dir.empty() && comm().rank() == 0; }

  /// Trains epochs epoch()+1 .. options().epochs over the places at `positions`. The task is trained in place
  /// (it holds or reaches the model the optimiser steps), so it is taken by non-const reference.
  template <class Task>
  void fit(const std::vector<Position>& positions, Task& task) {
    check_ranks_agree(comm(), o_.run_hash);  // different configurations or data: every rank stops
    sync_from_root();
    NeighbourIndex index(positions);
    if (writes()) {
      std::filesystem::create_directories(o_.out_dir);
      remove_stale_temporaries(o_.out_dir);  // left by a run killed mid-write
    }
    while (pos_.epoch < o_.epochs) run_epoch(index, positions, task);
  }
  /// TrainingHooks may be const or a temporary: a copy's std::functions share what they capture.
  template <class Batch, class U>
  void fit(const std::vector<Position>& positions, const TrainingHooks<Batch, U>& hooks) {
    TrainingHooks<Batch, U> copy = hooks;
    fit(positions, copy);
  }
  /// Any other const task (or temporary) would be copied with the model it holds, and the copy trained.
  template <class Task>
  void fit(const std::vector<Position>&, const Task&) {
    static_assert(detail::always_false<Task>, "Trainer::fit: pass the task as a non-const lvalue (a const task or a "
                                              "temporary would be copied, and a model it holds by value with it: the "
                                              "copy would be trained); const is fine only for TrainingHooks");
  }

  /// Runs one epoch (from the saved step when resuming mid-epoch) and returns its log line.
  template <class Task>
  EpochLog run_epoch(const NeighbourIndex& index, const std::vector<Position>& positions, Task& task) {
    static_assert(check_training_task<Task, T>());  // the one check of the task (fit() reaches it through here)
    const int e = pos_.epoch + 1;
    opt_.set_lr(lr_for_epoch(e));
    const SampledEpoch sampled = sampler_.epoch(index, {.batch_size = pos_.batch_size, .max_batches = o_.max_batches_per_epoch,
                                                        .seed = mix_seed(o_.seed, static_cast<std::uint64_t>(e))});
    const auto& batches = sampled.batches;
    MSSPLACE_CHECK(!batches.empty(), ValueError, "Trainer: epoch ", e, " has no batch (", positions.size(),
                   " places, batch size ", pos_.batch_size, "): too few places with a positive within 10 m");
    MSSPLACE_CHECK(pos_.step < static_cast<index_t>(batches.size()), ValueError, "Trainer: the checkpoint is at batch ",
                   pos_.step, " of epoch ", e, ", which has only ", batches.size(), " batches (different data?)");
    EpochLog log;
    log.epoch = e;
    log.batch_size = pos_.batch_size;
    log.skipped_batches = sampled.skipped_batches;
    log.lr = opt_.lr();
    ProgressTask bar(o_.progress && comm().rank() == 0 ? o_.progress_sink : nullptr, o_.label + " e" + std::to_string(e),
                     static_cast<long long>(batches.size()));
    const auto t0 = std::chrono::steady_clock::now();
    const double seconds_before = pos_.seconds, comm_before = comm().seconds();
    // Batch b is loaded with its own Rng (seed, e, b + 1), on the prefetcher's thread when prefetching:
    // the same batches whatever the timing, loading overlapping the previous steps.
    using Batch = task_batch_t<Task>;
    const auto first = static_cast<std::size_t>(pos_.step);
    data::Prefetcher<Batch> loader(
        [&](std::size_t k) {
          const std::size_t b = first + k;
          Rng rng(mix_seed(o_.seed, static_cast<std::uint64_t>(e), static_cast<std::uint64_t>(b) + 1));
          return task.load(batches[b], rng);
        },
        batches.size() - first, {.workers = o_.prefetch > 0 ? 1 : 0, .queue = std::max(1, o_.prefetch)});
    for (std::size_t b = first; b < batches.size(); ++b) {
      Batch batch = std::move(*loader.next());
      const StepStats s = step(batch, batches[b], positions, task, e, b, batches.size());
      pos_.sum_loss += s.loss;
      pos_.sum_rate += s.non_zero_rate;
      pos_.sum_pos += s.mean_pos_dist;
      pos_.sum_neg += s.mean_neg_dist;
      pos_.step = static_cast<index_t>(b + 1);
      if (bar)
        bar.update(static_cast<long long>(b + 1),
                   {{"loss", format_number(s.loss, "%.4f")},
                    {"nz", format_number(s.non_zero_rate, "%.2f")},
                    {"trip", std::to_string(s.num_non_zero) + "/" + std::to_string(s.num_triplets)},
                    {"bs", std::to_string(pos_.batch_size)},
                    {"lr", format_number(opt_.lr(), "%.0e")}});
      if (o_.checkpoint_every > 0 && pos_.step % o_.checkpoint_every == 0 && b + 1 < batches.size() && writes()) {
        pos_.seconds = seconds_before + std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        save_checkpoint(o_.out_dir + "/last");
      }
    }
    bar.end();
    const double nb = static_cast<double>(batches.size());
    log.batches = static_cast<index_t>(batches.size());
    log.loss = pos_.sum_loss / nb;
    log.non_zero_rate = pos_.sum_rate / nb;
    log.mean_pos_dist = pos_.sum_pos / nb;
    log.mean_neg_dist = pos_.sum_neg / nb;
    const bool validates = detail::task_validates(task);
    const bool validate_now = validates && (e % std::max(1, o_.validate_every) == 0 || e == o_.epochs);
    if constexpr (requires { task.validate(); })
      if (validate_now) log.val_ar_at_1 = task.validate();
    log.seconds = seconds_before + std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    log.comm_seconds = comm().seconds() - comm_before;
    const bool improved = validate_now && log.val_ar_at_1 > pos_.best_val;
    const double best_before = pos_.best_val;
    pos_ = RunPosition{.epoch = e, .step = 0, .batch_size = bs_policy_.next(pos_.batch_size, log.non_zero_rate),
                       .best_val = improved ? log.val_ar_at_1 : pos_.best_val, .base_lr = pos_.base_lr};
    history_.push_back(log);
    if (writes()) {
      // best before last: a kill in between redoes the epoch and writes the same best again
      if (improved || !validates || (e == o_.epochs && best_before < 0)) save_weights(o_.out_dir + "/best.safetensors");
      append_log(log);  // before the checkpoint: a kill in between leaves a line that resume drops and rewrites
      save_checkpoint(o_.out_dir + "/last");
    }
    return log;
  }

  double lr_for_epoch(int e) const { return schedule_.lr(e, pos_.base_lr); }

  void save_weights(const std::string& path) const { save_weights_file(path, model_, pos_, o_.metadata); }
  /// PREFIX.train.safetensors (everything resume needs, one atomic file) and PREFIX.safetensors (weights).
  void save_checkpoint(const std::string& prefix) const {
    save_training_checkpoint(prefix, model_, opt_, pos_, o_.seed, o_.metadata);
  }

  /// Restores a run saved by save_checkpoint (between epochs or mid-epoch). With
  /// several ranks only rank 0 reads the file; fit() broadcasts the state, and a
  /// failure is reported on every rank.
  void resume(const std::string& prefix) {
    std::string error;
    if (comm().rank() == 0) {
      try {
        pos_ = load_training_checkpoint(prefix, model_, opt_);
        if (writes()) trim_log();
      } catch (const std::exception& ex) {
        error = ex.what();
      }
    }
    comm().broadcast(error, 0);
    if (!error.empty()) fail<IoError>(comm().size() > 1 ? "rank 0 could not resume: " : "", error);
  }

 private:
  static Sched default_schedule(const TrainerOptions& o) {
    if constexpr (std::is_same_v<Sched, optim::MultiStepLR>) return optim::MultiStepLR{o.milestones, o.gamma};
    else return Sched{};
  }

  template <class Task>
  StepStats step(const task_batch_t<Task>& batch, const std::vector<index_t>& rows, const std::vector<Position>& positions,
                 Task& task, int e, std::size_t b, std::size_t nb) {
    using Batch = task_batch_t<Task>;
    const std::uint64_t seed = mix_seed(o_.seed ^ 0x5bd1e995ULL, static_cast<std::uint64_t>(e), b + 1);
    std::vector<Position> bp;
    for (index_t r : rows) bp.push_back(positions[static_cast<std::size_t>(r)]);
    StepStats s;
    if (comm().size() == 1 && (o_.chunk <= 0 || static_cast<index_t>(rows.size()) <= o_.chunk)) {
      s = single_pass(batch, bp, task, seed);
    } else {
      auto forward = [&](Context<T>& ctx, const Batch& x) { return task.forward(ctx, x); };
      const StepPlan plan{.chunk = o_.chunk, .comm = &comm()};
      if constexpr (requires { task.slice(batch, index_t{0}, index_t{1}); }) {
        if (detail::task_slices(task)) {
          auto slice = [&](const Batch& x, index_t i, index_t j) { return task.slice(x, i, j); };
          s = multistage_step<T>(model_, batch, bp, forward, slice, miner_, loss_, seed, plan, dist_, masks_);
        }
      }
      MSSPLACE_CHECK(detail::task_slices(task), ValueError,
                     "multi-stage step: the training hooks have no `slice` (needed for --chunk and for several ranks)");
    }
    MSSPLACE_CHECK(std::isfinite(s.loss), Error, "Trainer: loss is ", s.loss, " at epoch ", e, ", batch ", b + 1, " of ",
                   nb, "; stopping (lower the learning rate or check the inputs)");
    opt_.step();
    return s;
  }

  // The whole batch on one tape (the step of reference §8).
  template <class Task>
  StepStats single_pass(const task_batch_t<Task>& batch, const std::vector<Position>& bp, Task& task, std::uint64_t seed) {
    Context<T> ctx(Mode::train, seed);
    opt_.zero_grad();
    Var<T> emb = task.forward(ctx, batch);
    MSSPLACE_CHECK(emb.shape().rank() == 2 && emb.dim(0) == static_cast<index_t>(bp.size()), ShapeError,
                   "Trainer: the model returned descriptors of shape ", emb.shape().str(), " for a batch of ", bp.size());
    Triplets t;
    {
      NoGradGuard<T> ng(ctx);
      t = miner_.mine(dist_.matrix(emb.value()), masks_(bp));
    }
    auto res = loss_(emb, t);
    if (std::isfinite(res.stats.loss) && res.loss.requires_grad()) ctx.backward(res.loss);
    return {res.stats.loss, res.stats.non_zero_rate, res.stats.mean_pos_dist, res.stats.mean_neg_dist,
            res.stats.num_non_zero, res.stats.num_triplets};
  }

  // Parameters, buffers, optimiser state and run position from rank 0.
  void sync_from_root() {
    Collective& c = comm();
    if (c.size() == 1) return;
    visit_parameters(model_, [&](std::string_view, Param<T>& p) { c.broadcast(p.value.data(), p.value.numel(), 0); });
    if constexpr (requires { opt_.visit_state([](std::string_view, auto&) {}); })
      opt_.visit_state([&](std::string_view, auto& t) { c.broadcast(t.data(), static_cast<std::size_t>(t.numel()), 0); });
    std::vector<double> p = pos_.pack();
    if constexpr (requires { opt_.step_count(); }) p.push_back(static_cast<double>(opt_.step_count()));
    c.broadcast(p.data(), p.size(), 0);
    if constexpr (requires { opt_.set_step_count(1L); }) {
      opt_.set_step_count(static_cast<long>(p.back()));
      p.pop_back();
    }
    pos_ = RunPosition::unpack(p, "rank 0");
  }

  // The whole (small) log rewritten atomically: a kill never leaves half a line.
  void append_log(const EpochLog& log) const {
    const std::string path = o_.out_dir + "/log.jsonl";
    const std::string old = std::filesystem::exists(path) ? io::read_file(path) : std::string();
    io::write_file_atomic(path, old + log.json().dump() + "\n");
  }
  // Keeps the log lines of the epochs the checkpoint covers (a kill after a checkpoint and before its log line, or after
  // a log line whose epoch the checkpoint does not have yet, leaves the log consistent with the resumed run).
  void trim_log() const {
    const std::string path = o_.out_dir + "/log.jsonl";
    if (!std::filesystem::exists(path)) return;
    std::ifstream f(path);
    std::string kept;
    for (std::string l; std::getline(f, l);) {
      if (l.empty()) continue;
      const auto j = nlohmann::json::parse(l, nullptr, false);
      if (!j.is_discarded() && j.contains("epoch") && j["epoch"].get<int>() <= pos_.epoch) kept += l + "\n";
    }
    io::write_file_atomic(path, kept);
  }

  Model& model_;
  Opt& opt_;
  BS bs_policy_;
  MinerT miner_;
  Loss loss_;
  Dist dist_;
  Masks masks_;
  SamplerT sampler_;
  Sched schedule_;
  TrainerOptions o_;
  RunPosition pos_;
  std::vector<EpochLog> history_;
};

}  // namespace mssplace
