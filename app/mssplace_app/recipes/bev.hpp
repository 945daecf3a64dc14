#pragma once
// The bev recipe: the bev task (mssplace/task/bev.hpp; head "gem" or "netvlad") trained by
// the generic unimodal recipe (recipes/unimodal.hpp: positive pairs within 10 m,
// batch-hard triplets, --resume, several ranks) over the named KITTI-BEV sequences,
// with BEV augmentations; validation and model selection on a held-out part of those
// same sequences (recipes/bev_source.hpp). The sequences are BEVPlace's BEV images
// (--dataset kitti-bev) or raw KITTI Velodyne scans rasterised first (--dataset kitti). BevTrainConfig holds this recipe's defaults
// (docs/real-data.md).
#include <string>
#include <vector>

#include "mssplace/io/run_config.hpp"
#include "mssplace/task/bev.hpp"
#include "mssplace_app/recipes/bev_source.hpp"
#include "mssplace_app/recipes/unimodal.hpp"

namespace mssplace {

struct BevTrainConfig {
  std::string root;                                   ///< kitti-bev root (<root>/<seq>/imgs, pose.txt), or KITTI odometry's
  std::string dataset = "kitti-bev";                  ///< kitti-bev (BEV PNGs), or kitti (raw scans, rasterised first)
  std::vector<std::string> sequences{"02", "05", "06"};
  bool hold_out_queries = true;                       ///< leave each sequence's protocol queries out for validation
  index_t holdout_block = 0;                          ///< > 0: hold out every other block of this many query frames
  index_t val_stride = 3;                             ///< validation uses every k-th frame (speed; 1 = all)
  /// polar: heading-invariant; polar_wrap -1: a quarter of the sectors wrapped around (resolve_polar_wrap: 32 of 128)
  BevInputOptions input{.pool = 2, .polar_rings = 48, .polar_sectors = 128, .polar_wrap = -1};
  data::BevAugmentOptions augment{};
  bool use_augment = true;
  std::string head = "gem";                           ///< gem | netvlad
  int epochs = 30;                                    ///< 30 beat 6 and 12 on every unseen fold (docs/real-data.md)
  std::vector<int> milestones{20};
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
  std::string resume;                                 ///< checkpoint prefix (OUT/last) to continue from
  index_t chunk = 0;                                  ///< multi-stage step above this many frames per rank (0 = never)
  index_t checkpoint_every = 0;                       ///< mid-epoch checkpoints every k batches (0 = epoch ends only)
  int prefetch = 0;                                   ///< batches loaded ahead on a background thread (0 = none)
  Collective* collective = nullptr;                   ///< data-parallel ranks (nullptr: one process)
};

inline BevSplit bev_split(const BevTrainConfig& c) { return bev_split(bev_split_options(c)); }

struct BevTrainResult {
  double best_val_recall_at_1 = -1;
  int epochs = 0;
  std::vector<EpochLog> history;
  std::string best_weights, last_weights;
};

/// The configuration stored with BEV weights of this recipe (what the bev task writes; width x height: the frames').
inline io::RunConfig bev_run_config(const BevTrainConfig& c, int width = 151, int height = 151) {
  io::RunConfig rc;
  bev_run_config_into(rc, resolve_polar_wrap(c.input), c.head, c.sequences, width, height, c.dataset, bev_split_options(c).recorded_holdout_block());
  return rc;
}

/// The generic recipe's configuration of this bev run (the task "bev" or "bev-netvlad" by c.head).
inline UnimodalConfig unimodal_config(const BevTrainConfig& c) {
  MSSPLACE_CHECK(c.head == "gem" || c.head == "netvlad", ValueError, "unknown bev head '", c.head, "' (expected gem or netvlad)");
  UnimodalConfig u;
  u.modality = c.head == "gem" ? "bev" : "bev-netvlad";
  u.root = c.root;
  u.dataset = c.dataset;
  u.sequences = c.sequences;
  u.hold_out_queries = c.hold_out_queries;
  u.holdout_block = c.holdout_block;
  u.val_stride = c.val_stride;
  u.frame_stride = c.frame_stride;
  u.bev_input = resolve_polar_wrap(c.input);
  u.bev_augment = c.augment;
  u.augment = c.use_augment;
  u.epochs = c.epochs;
  u.milestones = c.milestones;
  u.lr = c.lr;
  u.weight_decay = c.weight_decay;
  u.batch_size = c.batch_size;
  u.batch_limit = c.batch_limit;
  u.dynamic_batch = c.dynamic_batch;
  u.seed = c.seed;
  u.out_dir = c.out_dir;
  u.max_batches_per_epoch = c.max_batches_per_epoch;
  u.validate_every = c.validate_every;
  u.progress = c.progress;
  u.progress_sink = c.progress_sink;
  u.eval_batch = c.eval_batch;
  u.resume = c.resume;
  u.chunk = c.chunk;
  u.checkpoint_every = c.checkpoint_every;
  u.prefetch = c.prefetch;
  u.collective = c.collective;
  return u;
}

/// Trains the BEV model of c.head on the named sequences.
inline BevTrainResult train_bev(const BevTrainConfig& c) {
  const UnimodalResult r = train_unimodal(unimodal_config(c));
  return {r.best_val_ar_at_1, r.epochs, r.history, r.best_weights, r.last_weights};
}

}  // namespace mssplace
