#pragma once
// The `bev` modality: place recognition from bird's-eye-view density images (KITTI in
// BEVPlace's layout, data/kitti_bev.hpp). Kept in its own header (model, frames, training,
// description) so it moves as one piece when the unimodal task is split per modality.
//   model     BevModel = ImageBranch<ResNet18FPN<1, 256>, GeM, Add>: the semantic branch's
//             trunk and head on one-channel BEV images (any trunk/head: BevBranch<Backbone, Head>)
//   input     pixels / 255, optionally averaged over pool x pool blocks (data::bev_to_tensor)
//   training  the unimodal trainer (positive pairs within 10 m, batch-hard triplets) over the
//             named sequences, with BEV augmentations (data/augment_bev.hpp); validation and model
//             selection on a held-out part of those same sequences: each sequence's BEVPlace query
//             range is left out of training and evaluated against its database range
//             (eval/frame_protocol.hpp), so no unnamed sequence is ever looked at.
#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

#include "mssplace/data/augment_bev.hpp"
#include "mssplace/data/bev_raster.hpp"
#include "mssplace/data/kitti_bev.hpp"
#include "mssplace/data/kitti_bev_polar.hpp"
#include "mssplace/eval/frame_protocol.hpp"
#include "mssplace/eval/recall.hpp"
#include "mssplace/io/run_config.hpp"
#include "mssplace/layers/netvlad.hpp"
#include "mssplace/models/image_branch.hpp"
#include "mssplace/optim/adam.hpp"
#include "mssplace/train/trainer.hpp"

namespace mssplace {

/// A BEV branch with any trunk and head (one "camera": the BEV image).
template <class Backbone, class Head>
using BevBranch = ImageBranch<Backbone, Head, Add<scalar_of_t<Backbone>>>;

/// The default BEV model: ResNet18 (conv1..layer3) + lateral 1x1 256 + GeM on one channel.
template <class T = float>
struct BevModel : ImageBranch<ResNet18FPN<1, 256, T>, GeM<T>, Add<T>> {
  using ImageBranch<ResNet18FPN<1, 256, T>, GeM<T>, Add<T>>::ImageBranch;
  static constexpr index_t dim = 256;
};

/// The same trunk with a NetVLAD head (32 clusters, OPR's projection back to 256).
template <class T = float>
struct BevNetVladModel : ImageBranch<ResNet18FPN<1, 256, T>, NetVLAD<256, 32, T>, Add<T>> {
  using ImageBranch<ResNet18FPN<1, 256, T>, NetVLAD<256, 32, T>, Add<T>>::ImageBranch;
  static constexpr index_t dim = 256;
};

/// Calls f(model) with a fresh BEV model of the named head ("gem" or "netvlad").
template <class F>
decltype(auto) with_bev_model(const std::string& head, std::uint64_t seed, F&& f) {
  Rng rng(seed);
  if (head == "netvlad") {
    BevNetVladModel<float> m(rng);
    return f(m);
  }
  MSSPLACE_CHECK(head == "gem", ValueError, "unknown bev head '", head, "' (expected gem or netvlad)");
  BevModel<float> m(rng);
  return f(m);
}

/// The frames of some sequences in memory, with positions kept apart between sequences.
struct BevFrames {
  std::vector<data::Image8> images;
  std::vector<Position> positions;
  std::vector<std::string> sequence;  ///< per frame
  std::vector<index_t> frame;         ///< per frame: its index in its sequence
  index_t size() const { return static_cast<index_t>(images.size()); }
};

struct BevInputOptions {
  int pool = 1;                        ///< average pool x pool pixel blocks before the network (1 = full resolution)
  int polar_rings = 0, polar_sectors = 0;  ///< > 0: resample to rings x sectors about the centre instead (pool unused)
  bool polar() const { return polar_rings > 0 && polar_sectors > 0; }
};

/// One BEV image as the network's input [1, h, w].
inline Tensor<float> bev_input(const data::Image8& img, const BevInputOptions& in) {
  return in.polar() ? data::bev_to_polar(img, in.polar_rings, in.polar_sectors) : data::bev_to_tensor(img, in.pool);
}

/// [B, 1, H, W] of the chosen frames (augmented when aug is given).
inline Tensor<float> bev_batch(const std::vector<data::Image8>& images, const std::vector<index_t>& rows,
                               const BevInputOptions& in, Rng* rng = nullptr, const data::BevAugmentOptions* aug = nullptr) {
  MSSPLACE_CHECK(!rows.empty(), ValueError, "bev_batch: no rows");
  std::vector<Tensor<float>> ts;
  for (index_t r : rows) {
    data::Image8 img = images.at(static_cast<std::size_t>(r));
    if (aug && rng) data::augment_bev(img, *rng, *aug);
    ts.push_back(bev_input(img, in));
  }
  const index_t H = ts[0].dim(1), W = ts[0].dim(2), n = H * W;
  auto out = Tensor<float>::empty({static_cast<index_t>(rows.size()), 1, H, W});
  for (std::size_t i = 0; i < ts.size(); ++i) std::copy(ts[i].data(), ts[i].data() + n, out.data() + static_cast<index_t>(i) * n);
  return out;
}

/// Descriptors [N, D] of every image (eval mode, no tape), in batches.
template <class Model>
Tensor<float> describe_bev(Model& model, const std::vector<data::Image8>& images, const BevInputOptions& in,
                           index_t batch = 32) {
  return eval::compute_descriptors(static_cast<index_t>(images.size()), [&](index_t b, index_t e) {
    std::vector<index_t> rows;
    for (index_t i = b; i < e; ++i) rows.push_back(i);
    Context<float> ctx(Mode::eval);
    NoGradGuard<float> ng(ctx);
    return model.forward(ctx, ctx.input(bev_batch(images, rows, in))).value().clone();
  }, batch);
}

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

/// Input options of BEV weights from their configuration (pool from bev.pool; IoError when it is not a bev run).
inline BevInputOptions bev_input_options(const io::RunConfig& rc) {
  MSSPLACE_CHECK(rc.modality == "bev", IoError, rc.source, ": weights of modality '", rc.modality,
                 "', not a bev model (train one with `mssplace train --dataset kitti-bev`)");
  BevInputOptions in;
  if (rc.bev.is_object() && rc.bev.contains("pool")) {
    MSSPLACE_CHECK(rc.bev["pool"].is_number_integer() && rc.bev["pool"].get<int>() >= 1, IoError, rc.source,
                   ": mssplace.config key 'bev.pool' must be a positive integer, got ", rc.bev["pool"].dump());
    in.pool = rc.bev["pool"].get<int>();
  }
  for (auto [key, field] : {std::pair{"polar_rings", &in.polar_rings}, std::pair{"polar_sectors", &in.polar_sectors}})
    if (rc.bev.is_object() && rc.bev.contains(key)) {
      MSSPLACE_CHECK(rc.bev[key].is_number_integer() && rc.bev[key].get<int>() >= 0, IoError, rc.source,
                     ": mssplace.config key 'bev.", key, "' must be a non-negative integer, got ", rc.bev[key].dump());
      *field = rc.bev[key].get<int>();
    }
  return in;
}

/// The head a BEV run configuration names (extra.head; "gem" when not recorded).
inline std::string bev_head(const io::RunConfig& rc) {
  if (!rc.extra.is_object() || !rc.extra.contains("head")) return "gem";
  MSSPLACE_CHECK(rc.extra["head"].is_string(), IoError, rc.source, ": mssplace.config key 'extra.head' must be a string");
  return rc.extra["head"].get<std::string>();
}

/// Trains `model` (a BEV branch) on the named sequences of c.
template <class Model>
BevTrainResult train_bev_model(const BevTrainConfig& c, Model& model) {
  const BevSplit sp = bev_split(c);
  optim::Adam<float> adam(model, {.lr = c.lr, .weight_decay = c.weight_decay});
  TrainingHooks<Tensor<float>> hooks;
  hooks.load = [&](const std::vector<index_t>& rows, Rng& rng) {
    return bev_batch(sp.train.images, rows, c.input, &rng, c.use_augment ? &c.augment : nullptr);
  };
  hooks.forward = [&](Context<float>& ctx, const Tensor<float>& b) { return model.forward(ctx, ctx.input(b)); };
  if (!sp.val.empty())
    hooks.validate = [&]() {
      double sum = 0;
      for (std::size_t k = 0; k < sp.val.size(); ++k) {
        const Tensor<float> d = describe_bev(model, sp.val[k].images, c.input, c.eval_batch);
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
  return with_bev_model(c.head, c.seed, [&](auto& m) { return train_bev_model(c, m); });
}

}  // namespace mssplace
