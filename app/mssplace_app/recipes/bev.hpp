#pragma once
// The bev recipe: trains a bev task (mssplace/task/bev.hpp) with the unimodal trainer
// (positive pairs within 10 m, batch-hard triplets) over the named KITTI-BEV sequences,
// with BEV augmentations; validation and model selection on a held-out part of those
// same sequences: each sequence's BEVPlace query range is left out of training and
// evaluated against its database range (eval/frame_protocol.hpp), so no unnamed
// sequence is ever looked at.
#include <algorithm>
#include <functional>
#include <string>
#include <vector>

#include "mssplace/eval/frame_protocol.hpp"
#include "mssplace/io/run_config.hpp"
#include "mssplace/optim/adam.hpp"
#include "mssplace/task/bev.hpp"
#include "mssplace/train/trainer.hpp"

namespace mssplace {

struct BevTrainConfig {
  std::string root;                                   ///< kitti-bev root (<root>/<seq>/imgs, pose.txt)
  std::vector<std::string> sequences{"02", "05", "06"};
  bool hold_out_queries = true;                       ///< leave each sequence's protocol queries out for validation
  index_t val_stride = 3;                             ///< validation uses every k-th frame (speed; 1 = all)
  BevInputOptions input{.pool = 2, .polar_rings = 48, .polar_sectors = 128};  ///< polar: heading-invariant (docs/real-data.md)
  data::BevAugmentOptions augment{};
  bool use_augment = true;
  std::string head = "gem";                           ///< gem | netvlad
  int epochs = 6;
  std::vector<int> milestones{4};
  double lr = 1e-3, weight_decay = 1e-4;
  index_t batch_size = 16, batch_limit = 64;
  bool dynamic_batch = true;
  index_t frame_stride = 2;                           ///< train on every k-th frame (1 = all; frames are ~1 m apart)
  std::uint64_t seed = 3121999;
  std::string out_dir;
  index_t max_batches_per_epoch = 0;
  int validate_every = 1;
  bool progress = true;
  ProgressSink* progress_sink = nullptr;            ///< where epoch progress goes (the CLI passes its terminal bar)
  index_t eval_batch = 32;
};

/// Training and validation frames of the named sequences (validation: the held-out query ranges,
/// plus their database ranges to search in, every val_stride-th frame).
struct BevSplit {
  BevFrames train;
  std::vector<BevFrames> val;                 ///< one per sequence with a protocol
  std::vector<eval::FrameProtocol> val_protocol;
};

inline BevSplit bev_split(const BevTrainConfig& c) {
  MSSPLACE_CHECK(!c.sequences.empty(), ValueError, "train bev: no sequences");
  MSSPLACE_CHECK(c.val_stride >= 1 && c.frame_stride >= 1, ValueError, "train bev: strides must be >= 1");
  // Open (and check) every sequence before decoding any image: a broken layout fails fast.
  std::vector<data::KittiBevSequence> seqs;
  for (const auto& s : c.sequences) seqs.push_back(data::open_kitti_bev(c.root, s));
  BevSplit sp;
  for (std::size_t k = 0; k < seqs.size(); ++k) {
    const auto& seq = seqs[k];
    const bool has_protocol = std::find(eval::bevplace_sequences().begin(), eval::bevplace_sequences().end(),
                                        seq.sequence()) != eval::bevplace_sequences().end();
    auto images = seq.load_all();
    const double offset = 1e6 * static_cast<double>(k + 1);  // sequences never neighbour each other
    eval::FrameProtocol p;
    if (has_protocol) p = eval::bevplace_protocol(seq.sequence());
    const bool hold = c.hold_out_queries && has_protocol;
    BevFrames val;
    bool first_query = true;
    eval::FrameProtocol vp = p;
    vp.name = p.name + "-holdout";
    for (index_t i = 0; i < seq.size(); ++i) {
      const bool is_query = hold && i >= p.query_first && i <= p.query_last;
      Position pos = seq.positions()[static_cast<std::size_t>(i)];
      if (!is_query && i % c.frame_stride == 0) {
        sp.train.images.push_back(images[static_cast<std::size_t>(i)]);
        sp.train.positions.push_back({pos.northing + offset, pos.easting});
        sp.train.sequence.push_back(seq.sequence());
        sp.train.frame.push_back(i);
      }
      const bool in_db = i >= p.db_first && i <= p.db_last, in_q = i >= p.query_first && i <= p.query_last;
      if (hold && (in_db || in_q) && i % c.val_stride == 0) {
        if (in_q && first_query) vp.query_first = val.size(), first_query = false;
        if (in_db) vp.db_last = val.size();
        vp.query_last = val.size();
        val.images.push_back(images[static_cast<std::size_t>(i)]);
        val.positions.push_back(pos);
        val.sequence.push_back(seq.sequence());
        val.frame.push_back(i);
      }
    }
    if (hold) {
      vp.db_first = 0;
      sp.val.push_back(std::move(val));
      sp.val_protocol.push_back(vp);
    }
  }
  MSSPLACE_CHECK(sp.train.size() > 0, ValueError, "train bev: no training frames");
  return sp;
}

struct BevTrainResult {
  double best_val_recall_at_1 = -1;
  int epochs = 0;
  std::vector<EpochLog> history;
  std::string best_weights, last_weights;
};

/// The configuration stored with BEV weights: what describe/eval need to feed the model the
/// same inputs (image size after pooling, normalisation pixels / 255, the pool) and where it came from.
inline io::RunConfig bev_run_config(const BevTrainConfig& c, int width = 151, int height = 151) {
  io::RunConfig rc;
  rc.modality = "bev";
  const bool polar = c.input.polar();
  rc.image = io::ImageConfig{polar ? c.input.polar_rings : height / c.input.pool,
                             polar ? c.input.polar_sectors : width / c.input.pool, {0.0}, {1.0}};
  rc.bev = {{"source", "bevplace-density-png"}, {"width", width}, {"height", height}, {"pool", c.input.pool},
            {"polar_rings", c.input.polar_rings}, {"polar_sectors", c.input.polar_sectors}, {"scale", "pixel/255"},
            {"raster", data::bev_options_to_json(data::BevRasterOptions{})}};  // for raw scans (describe --clouds)
  rc.dataset = "kitti-bev";
  std::string seqs;
  for (const auto& s : c.sequences) seqs += (seqs.empty() ? "" : ",") + s;
  rc.protocol = "bevplace (positives < 5 m); model selection on the held-out query ranges of " + seqs;
  rc.extra = {{"head", c.head}, {"sequences", c.sequences}};
  return rc;
}

/// What the Trainer trains on: a bev task bound to the training frames (a TrainingTask).
template <class Model>
struct BevTraining {
  BevTask<Model>& task;
  const std::vector<data::Image8>& images;
  const data::BevAugmentOptions* augment = nullptr;  ///< nullptr: no augmentation
  std::function<double()> validate;                   ///< empty: no validation split
  Tensor<float> load(const std::vector<index_t>& rows, Rng& rng) const { return task.load(images, rows, &rng, augment); }
  Var<float> forward(Context<float>& ctx, const Tensor<float>& b) { return task.forward(ctx, b); }
};

/// Trains the task's model (a BEV branch) on the named sequences of c.
template <class Model>
BevTrainResult train_bev_task(const BevTrainConfig& c, BevTask<Model>& task) {
  const BevSplit sp = bev_split(c);
  Model& model = task.model;
  optim::Adam<float> adam(model, {.lr = c.lr, .weight_decay = c.weight_decay});
  BevTraining<Model> hooks{task, sp.train.images, c.use_augment ? &c.augment : nullptr, {}};
  if (!sp.val.empty())
    hooks.validate = [&]() {
      double sum = 0;
      for (std::size_t k = 0; k < sp.val.size(); ++k) {
        const Tensor<float> d = task.describe(sp.val[k].images, c.eval_batch);
        sum += eval::evaluate_frames(sp.val[k].positions, d, sp.val_protocol[k]).at(1);
      }
      return sum / static_cast<double>(sp.val.size());
    };
  TrainerOptions to{.epochs = c.epochs, .milestones = c.milestones, .seed = c.seed, .out_dir = c.out_dir,
                    .progress = c.progress, .progress_sink = c.progress_sink, .max_batches_per_epoch = c.max_batches_per_epoch, .label = "bev",
                    .validate_every = c.validate_every};
  to.metadata[io::RunConfig::metadata_key] = bev_run_config(c, sp.train.images[0].width, sp.train.images[0].height).to_json().dump();
  BevTrainResult r;
  auto finish = [&](auto& trainer) {
    trainer.fit(sp.train.positions, hooks);
    r.best_val_recall_at_1 = trainer.best_val();
    r.epochs = trainer.epoch();
    r.history = trainer.history();
  };
  with_batch_size_policy(c.dynamic_batch, c.batch_size, c.batch_limit, [&](auto bs) {
    Trainer trainer(model, adam, bs, BatchHardMiner{}, TripletMarginLoss<>{}, to);
    finish(trainer);
  });
  if (!c.out_dir.empty()) r.best_weights = c.out_dir + "/best.safetensors", r.last_weights = c.out_dir + "/last.safetensors";
  return r;
}

/// Trains the BEV model of c.head on the named sequences.
inline BevTrainResult train_bev(const BevTrainConfig& c) {
  return with_bev_task(c.head, c.input, c.seed, [&](auto& t) { return train_bev_task(c, t); });
}

}  // namespace mssplace
