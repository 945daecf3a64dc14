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
// the run state between epochs is exactly: weights, optimiser moments, batch
// size, best AR@1 and the epoch number. Those are what a checkpoint holds
// (OUT/last.safetensors: weights with PyTorch names, loadable by
// `mssplace infer`; OUT/last.train.safetensors: optimiser state + metadata),
// and resuming continues the same run bit for bit.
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

#include "mssplace/io/state_dict.hpp"
#include "mssplace/loss/triplet_margin.hpp"
#include "mssplace/mining/miner_concept.hpp"
#include "mssplace/train/batch_sampler.hpp"
#include "mssplace/train/batch_size.hpp"
#include "mssplace/train/optimizer_concept.hpp"
#include "mssplace/util/progress.hpp"

namespace mssplace {

struct TrainerOptions {
  int epochs = 80;
  std::vector<int> milestones{40, 60};  ///< MultiStepLR: lr *= gamma after these epochs
  double gamma = 0.1;
  std::uint64_t seed = 3121999;
  std::string out_dir;                  ///< where log.jsonl, best/last checkpoints go ("" = nowhere)
  bool progress = true;
  index_t max_batches_per_epoch = 0;    ///< 0 = all
  std::string label = "train";
  int validate_every = 1;               ///< validate every k epochs (and always after the last one)
  std::map<std::string, std::string> metadata;  ///< extra safetensors metadata of every weights file (e.g. the run's config)
};

/// One epoch's line of log.jsonl.
struct EpochLog {
  int epoch = 0;
  double loss = 0, non_zero_rate = 0, lr = 0, val_ar_at_1 = -1, seconds = 0;
  index_t batch_size = 0, batches = 0;
  double mean_pos_dist = 0, mean_neg_dist = 0;
  nlohmann::json json() const {
    return {{"epoch", epoch}, {"loss", loss}, {"non_zero_rate", non_zero_rate}, {"batch_size", batch_size},
            {"lr", lr}, {"val_ar_at_1", val_ar_at_1}, {"batches", batches}, {"seconds", seconds},
            {"mean_pos_dist", mean_pos_dist}, {"mean_neg_dist", mean_neg_dist}};
  }
};

/// What the trainer needs from the task: how to load a batch (with the
/// augmentations of the train split, drawing from `rng`) and how to compute its
/// descriptors [B, D] with the model.
template <class Batch>
struct TrainingHooks {
  std::function<Batch(const std::vector<index_t>& rows, Rng& rng)> load;
  std::function<Var<float>(Context<float>& ctx, const Batch& batch)> forward;
  std::function<double()> validate;  ///< AR@1 in [0, 1] of the current model (eval mode); may be empty
};

template <class Model, Optimizer Opt, BatchSizePolicy BS = DynamicBatchSize, Miner MinerT = BatchHardMiner,
          TripletLoss Loss = TripletMarginLoss<>>
class Trainer {
 public:
  Trainer(Model& model, Opt& opt, BS bs = {}, MinerT miner = {}, Loss loss = {}, TrainerOptions o = {})
      : model_(model), opt_(opt), bs_policy_(bs), miner_(miner), loss_(loss), o_(o), base_lr_(opt.lr()) {
    batch_size_ = bs_policy_.initial();
  }

  const TrainerOptions& options() const { return o_; }
  int epoch() const { return epoch_; }
  index_t batch_size() const { return batch_size_; }
  double best_val() const { return best_val_; }
  const std::vector<EpochLog>& history() const { return history_; }

  /// Trains epochs epoch()+1 .. options().epochs over the places at `positions`.
  template <class Batch>
  void fit(const std::vector<Position>& positions, const TrainingHooks<Batch>& hooks) {
    NeighbourIndex index(positions);
    if (!o_.out_dir.empty()) std::filesystem::create_directories(o_.out_dir);
    while (epoch_ < o_.epochs) run_epoch(index, positions, hooks);
  }

  /// Runs one epoch and returns its log line.
  template <class Batch>
  EpochLog run_epoch(const NeighbourIndex& index, const std::vector<Position>& positions,
                     const TrainingHooks<Batch>& hooks) {
    const int e = epoch_ + 1;
    opt_.set_lr(lr_for_epoch(e));
    BatchSampler sampler(index, {.batch_size = batch_size_, .max_batches = o_.max_batches_per_epoch,
                                 .seed = mix_seed(o_.seed, static_cast<std::uint64_t>(e))});
    const auto batches = sampler.epoch();
    MSSPLACE_CHECK(!batches.empty(), ValueError, "Trainer: epoch ", e, " has no batch (", positions.size(),
                   " places, batch size ", batch_size_, "): too few places with a positive within 10 m");
    EpochLog log;
    log.epoch = e;
    log.batch_size = batch_size_;
    log.lr = opt_.lr();
    std::optional<Progress> bar;
    if (o_.progress) bar.emplace(o_.label + " e" + std::to_string(e), static_cast<long long>(batches.size()));
    const auto t0 = std::chrono::steady_clock::now();
    double sum_loss = 0, sum_rate = 0, sum_pos = 0, sum_neg = 0;
    for (std::size_t b = 0; b < batches.size(); ++b) {
      const auto& rows = batches[b];
      Rng rng(mix_seed(o_.seed, static_cast<std::uint64_t>(e), b + 1));
      Batch batch = hooks.load(rows, rng);
      Context<float> ctx(Mode::train, mix_seed(o_.seed ^ 0x5bd1e995ULL, static_cast<std::uint64_t>(e), b + 1));
      opt_.zero_grad();
      Var<float> emb = hooks.forward(ctx, batch);
      MSSPLACE_CHECK(emb.shape().rank() == 2 && emb.dim(0) == static_cast<index_t>(rows.size()), ShapeError,
                     "Trainer: the model returned descriptors of shape ", emb.shape().str(), " for a batch of ",
                     rows.size());
      std::vector<Position> bp;
      for (index_t r : rows) bp.push_back(positions[static_cast<std::size_t>(r)]);
      Triplets t;
      {
        NoGradGuard<float> ng(ctx);
        t = miner_.mine(EuclideanDistance{}.matrix(emb.value()), make_masks(bp));
      }
      auto res = loss_(emb, t);
      MSSPLACE_CHECK(std::isfinite(res.stats.loss), Error, "Trainer: loss is ", res.stats.loss, " at epoch ", e,
                     ", batch ", b + 1, " of ", batches.size(), "; stopping (lower the learning rate or check the inputs)");
      if (res.loss.requires_grad()) ctx.backward(res.loss);
      opt_.step();
      sum_loss += res.stats.loss;
      sum_rate += res.stats.non_zero_rate;
      sum_pos += res.stats.mean_pos_dist;
      sum_neg += res.stats.mean_neg_dist;
      if (o_.progress)
        bar->update(static_cast<long long>(b + 1),
                   {{"loss", Progress::fmt(res.stats.loss, "%.4f")},
                    {"nz", Progress::fmt(res.stats.non_zero_rate, "%.2f")},
                    {"trip", std::to_string(res.stats.num_non_zero) + "/" + std::to_string(res.stats.num_triplets)},
                    {"bs", std::to_string(batch_size_)},
                    {"lr", Progress::fmt(opt_.lr(), "%.0e")}});
    }
    if (bar) bar->finish();
    const double nb = static_cast<double>(batches.size());
    log.batches = static_cast<index_t>(batches.size());
    log.loss = sum_loss / nb;
    log.non_zero_rate = sum_rate / nb;
    log.mean_pos_dist = sum_pos / nb;
    log.mean_neg_dist = sum_neg / nb;
    batch_size_ = bs_policy_.next(batch_size_, log.non_zero_rate);
    const bool validate_now = hooks.validate && (e % std::max(1, o_.validate_every) == 0 || e == o_.epochs);
    if (validate_now) log.val_ar_at_1 = hooks.validate();
    log.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    epoch_ = e;
    history_.push_back(log);
    const bool improved = validate_now && log.val_ar_at_1 > best_val_;
    if (improved) best_val_ = log.val_ar_at_1;
    if (!o_.out_dir.empty()) {
      append_log(log);
      save_checkpoint(o_.out_dir + "/last");
      if (improved || !hooks.validate || (epoch_ == o_.epochs && best_val_ < 0))
        save_weights(o_.out_dir + "/best.safetensors");
    }
    return log;
  }

  double lr_for_epoch(int e) const {
    double lr = base_lr_;
    for (int m : o_.milestones)
      if (e > m) lr *= o_.gamma;
    return lr;
  }

  void save_weights(const std::string& path) const {
    io::SafeTensors st = io::state_dict(model_);
    for (const auto& [k, v] : o_.metadata) st.metadata[k] = v;
    st.metadata["epoch"] = std::to_string(epoch_);
    st.metadata["format"] = "mssplace-weights";
    st.save(path);
  }
  /// PREFIX.safetensors (weights) and PREFIX.train.safetensors (optimiser + run state).
  void save_checkpoint(const std::string& prefix) const {
    io::SafeTensors s;
    save_optimizer_state(opt_, s);
    s.metadata["epoch"] = std::to_string(epoch_);
    s.metadata["batch_size"] = std::to_string(batch_size_);
    s.metadata["best_val"] = std::to_string(best_val_);
    s.metadata["base_lr"] = std::to_string(base_lr_);
    s.metadata["seed"] = std::to_string(o_.seed);
    s.save(prefix + ".train.safetensors");  // written first: a crash between the two leaves weights of epoch e-1
    save_weights(prefix + ".safetensors");   // with state of epoch e, which resume() detects below
  }
  /// Restores a run saved by save_checkpoint; continues at the next epoch.
  void resume(const std::string& prefix) {
    const auto w = io::SafeTensors::load(prefix + ".safetensors");
    const auto s = io::SafeTensors::load(prefix + ".train.safetensors");
    auto meta = [&](const io::SafeTensors& f, const char* k) {
      auto it = f.metadata.find(k);
      MSSPLACE_CHECK(it != f.metadata.end(), IoError, f.source, ": not a mssplace checkpoint (no '", k, "' metadata)");
      return it->second;
    };
    MSSPLACE_CHECK(meta(w, "epoch") == meta(s, "epoch"), IoError, prefix,
                   ": weights and training state are from different epochs (", meta(w, "epoch"), " vs ",
                   meta(s, "epoch"), "); the run was interrupted while saving — resume from the other checkpoint");
    io::load_state_dict(model_, w);
    load_optimizer_state(opt_, s);
    epoch_ = std::stoi(meta(s, "epoch"));
    batch_size_ = std::stol(meta(s, "batch_size"));
    best_val_ = std::stod(meta(s, "best_val"));
    base_lr_ = std::stod(meta(s, "base_lr"));
  }

 private:
  void append_log(const EpochLog& log) const {
    std::ofstream f(o_.out_dir + "/log.jsonl", std::ios::app);
    MSSPLACE_CHECK(f.good(), IoError, o_.out_dir, "/log.jsonl: cannot open for appending");
    f << log.json().dump() << "\n";
    f.flush();
  }

  Model& model_;
  Opt& opt_;
  BS bs_policy_;
  MinerT miner_;
  Loss loss_;
  TrainerOptions o_;
  double base_lr_;
  int epoch_ = 0;
  index_t batch_size_ = 16;
  double best_val_ = -1;
  std::vector<EpochLog> history_;
};

}  // namespace mssplace
