#pragma once
// The source of the bev tasks for the generic recipe (recipes/unimodal.hpp): the named
// KITTI-BEV sequences in memory, each sequence's BEVPlace query range left out of
// training and evaluated against its database range (eval/frame_protocol.hpp), so no
// unnamed sequence is ever looked at. A task whose Source is BevFrames gets from here
// what the recipe asks of a source: open_task_splits (the training frames and the
// held-out validation), source_positions, source_fingerprint (what every rank must
// agree on), has_validation and validate_split (mean Recall@1 over the sequences).
#include <algorithm>
#include <filesystem>
#include <string>
#include <type_traits>
#include <vector>

#include "mssplace/data/bev_raster.hpp"
#include "mssplace/data/kitti.hpp"
#include "mssplace/data/kitti_bev.hpp"
#include "mssplace/eval/frame_protocol.hpp"
#include "mssplace/task/bev.hpp"

namespace mssplace {

/// Which frames of which sequences train and validate.
struct BevSplitOptions {
  std::string root;                      ///< kitti-bev root (<root>/<seq>/imgs, pose.txt) or KITTI odometry root
  std::vector<std::string> sequences{"02", "05", "06"};
  std::string dataset = "kitti-bev";     ///< kitti-bev, or kitti: <root>/sequences/<seq>/velodyne/*.bin rasterised
  bool hold_out_queries = true;          ///< leave each sequence's protocol queries out for validation
  index_t holdout_block = 0;             ///< > 0: hold out only every other block of this many query frames
  index_t val_stride = 3;                ///< validation uses every k-th frame (speed; 1 = all)
  index_t frame_stride = 2;              ///< train on every k-th frame (1 = all; frames are ~1 m apart)
  /// The block the train split records (BevFrames::holdout_block): 0 when nothing is held out.
  index_t recorded_holdout_block() const { return hold_out_queries ? holdout_block : 0; }
};

/// The split options of a recipe configuration (BevTrainConfig, UnimodalConfig: the same field names).
template <class Config>
BevSplitOptions bev_split_options(const Config& c) {
  return {.root = c.root, .sequences = c.sequences, .dataset = c.dataset, .hold_out_queries = c.hold_out_queries,
          .holdout_block = c.holdout_block, .val_stride = c.val_stride, .frame_stride = c.frame_stride};
}

/// The held-out validation: per sequence with a protocol, its frames and the protocol over them.
struct BevValidation {
  std::vector<BevFrames> parts;
  std::vector<eval::FrameProtocol> protocols;
};

/// Training and validation frames of the named sequences (validation: the held-out query ranges,
/// plus their database ranges to search in, every val_stride-th frame).
struct BevSplit {
  BevFrames train;
  std::vector<BevFrames> val;                 ///< one per sequence with a protocol
  std::vector<eval::FrameProtocol> val_protocol;
};

/// One sequence's frames as BEV images, with their positions.
struct BevSequenceData {
  std::string name;
  std::vector<Position> positions;
  std::vector<data::Image8> images;
};

/// Every named sequence in c.dataset's layout. All are opened (and checked: directories, pose
/// and calibration files, one image or scan per pose) before any image is decoded or scan
/// rasterised, so a broken layout fails before the slow part.
inline std::vector<BevSequenceData> load_bev_sequences(const BevSplitOptions& c) {
  MSSPLACE_CHECK(c.dataset == "kitti-bev" || c.dataset == "kitti", ValueError, "train bev: dataset '", c.dataset,
                 "' (expected kitti-bev or kitti)");
  std::vector<BevSequenceData> out;
  if (c.dataset == "kitti-bev") {
    std::vector<data::KittiBevSequence> seqs;
    for (const auto& s : c.sequences) seqs.push_back(data::open_kitti_bev(c.root, s));
    for (const auto& s : seqs) out.push_back({s.sequence(), s.positions(), s.load_all()});
    return out;
  }
  std::vector<data::KittiSequence> seqs;
  for (const auto& s : c.sequences) {
    const std::string dir = data::kitti_sequence_dir(c.root, s);
    MSSPLACE_CHECK(std::filesystem::is_directory(dir), IoError, dir, ": no such KITTI sequence directory (layout: ",
                   c.root, "/sequences/NN/velodyne/*.bin with calib.txt and poses)");
    seqs.emplace_back(dir);
    const auto& q = seqs.back();
    for (index_t i = 0; i < q.size(); ++i)
      MSSPLACE_CHECK(q.has_scan(i), IoError, q.scan_path(i), ": missing scan (the poses of ", dir, " list ", q.size(),
                     " frames, so scans 000000..", q.size() - 1, " are expected)");
  }
  // The rasteriser's defaults: what BevFrames::run_config records as bev.raster for describe --clouds.
  for (std::size_t k = 0; k < seqs.size(); ++k) {
    std::vector<std::string> files;
    for (index_t i = 0; i < seqs[k].size(); ++i) files.push_back(seqs[k].scan_path(i));
    out.push_back({c.sequences[k], data::kitti_positions(seqs[k]),
                   data::rasterise_scans(files, data::CloudFormat::f32_xyzr, data::BevRasterOptions{})});
  }
  return out;
}

inline BevSplit bev_split(const BevSplitOptions& c) {
  MSSPLACE_CHECK(!c.sequences.empty(), ValueError, "train bev: no sequences");
  MSSPLACE_CHECK(c.val_stride >= 1 && c.frame_stride >= 1, ValueError, "train bev: strides must be >= 1");
  MSSPLACE_CHECK(c.holdout_block >= 0, ValueError, "train bev: --holdout-block ", c.holdout_block, " (expected >= 0)");
  std::vector<BevSequenceData> seqs = load_bev_sequences(c);
  BevSplit sp;
  sp.train.sequences = c.sequences;
  sp.train.dataset = c.dataset;
  sp.train.holdout_block = c.recorded_holdout_block();
  for (std::size_t k = 0; k < seqs.size(); ++k) {
    auto& seq = seqs[k];
    const index_t size = static_cast<index_t>(seq.images.size());
    const bool has_protocol = std::find(eval::bevplace_sequences().begin(), eval::bevplace_sequences().end(),
                                        seq.name) != eval::bevplace_sequences().end();
    auto& images = seq.images;
    const double offset = 1e6 * static_cast<double>(k + 1);  // sequences never neighbour each other
    eval::FrameProtocol p;
    if (has_protocol) p = eval::bevplace_protocol(seq.name);
    const bool hold = c.hold_out_queries && has_protocol;
    BevFrames val;
    val.sequences = {seq.name};
    val.dataset = c.dataset;
    bool first_query = true;
    eval::FrameProtocol vp = p;
    vp.name = p.name + "-holdout";
    for (index_t i = 0; i < size; ++i) {
      // Held out: the query range, or (holdout_block > 0) its even-numbered blocks, the others train.
      const bool is_query = hold && i >= p.query_first && i <= p.query_last &&
                            (c.holdout_block <= 0 || (i - p.query_first) / c.holdout_block % 2 == 0);
      Position pos = seq.positions[static_cast<std::size_t>(i)];
      if (!is_query && i % c.frame_stride == 0) {
        sp.train.images.push_back(images[static_cast<std::size_t>(i)]);
        sp.train.positions.push_back({pos.northing + offset, pos.easting});
        sp.train.sequence.push_back(seq.name);
        sp.train.frame.push_back(i);
      }
      const bool in_db = i >= p.db_first && i <= p.db_last;
      if (hold && (in_db || is_query) && i % c.val_stride == 0) {
        if (is_query && first_query) vp.query_first = val.size(), first_query = false;
        if (in_db) vp.db_last = val.size();
        vp.query_last = val.size();
        val.images.push_back(images[static_cast<std::size_t>(i)]);
        val.positions.push_back(pos);
        val.sequence.push_back(seq.name);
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

// ---- what the generic recipe asks of a source ---------------------------------

/// The training frames and the held-out validation of the sequences c names (c: the recipe's configuration).
template <class Config>
TaskSplits<BevFrames, BevValidation> open_task_splits(std::type_identity<BevFrames>, const Config& c) {
  MSSPLACE_CHECK(c.dataset == "kitti-bev" || c.dataset == "kitti", ValueError, "the ", c.modality,
                 " modality trains on --dataset kitti-bev or kitti, not ", c.dataset);
  BevSplit sp = bev_split(bev_split_options(c));
  return {std::move(sp.train), BevValidation{std::move(sp.val), std::move(sp.val_protocol)}};
}

inline std::vector<Position> source_positions(const BevFrames& f) { return f.positions; }

inline std::string source_fingerprint(const BevFrames& f) {
  std::string s;
  for (index_t i = 0; i < f.size(); ++i) {
    const auto k = static_cast<std::size_t>(i);
    s += "|" + f.sequence[k] + "," + std::to_string(f.frame[k]) + "," + std::to_string(f.positions[k].northing) + "," +
         std::to_string(f.positions[k].easting);
  }
  return s;
}
inline std::string source_fingerprint(const BevValidation& v) {
  std::string s;
  for (const auto& p : v.parts) s += source_fingerprint(p);
  return s;
}

inline bool has_validation(const BevValidation& v) { return !v.parts.empty(); }

/// Mean Recall@1 over the held-out sequences (each searched in its own database range).
template <class Tk, class Config, class Result>
double validate_split(Tk& task, const BevValidation& v, const Config& c, Result&) {
  double sum = 0;
  for (std::size_t k = 0; k < v.parts.size(); ++k) {
    const Tensor<float> d = describe(task, v.parts[k], c.eval_batch);
    sum += eval::evaluate_frames(v.parts[k].positions, d, v.protocols[k]).at(1);
  }
  return sum / static_cast<double>(v.parts.size());
}

}  // namespace mssplace
