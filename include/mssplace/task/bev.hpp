#pragma once
// The `bev` tasks: place recognition from bird's-eye-view density images (KITTI in
// BEVPlace's layout, data/kitti_bev.hpp), tasks of task/task.hpp whose source is
// frames in memory (`using Source = BevFrames`) instead of a PlaceDataset; they are
// registered in BuiltinTasks as "bev" (GeM head) and "bev-netvlad", and the recipe
// opens their held-out validation split (app/mssplace_app/recipes/bev_source.hpp):
//   model     BevModel = ImageBranch<CircularWrap<RotationMax<ResNet18FPN<1, 256>>>, GeM, Add>: the
//             semantic branch's trunk and head on one-channel BEV images (any trunk/head:
//             BevBranch<Backbone, Head>), or BevNetVladModel (--head netvlad); --rotations R runs the
//             trunk over R turns of the input and keeps the maximum (compose/rotation_max.hpp; R = 1:
//             the trunk alone); --polar-wrap K lets it see the polar sectors as a circle
//             (compose/circular_wrap.hpp; K = 0: the trunk alone)
//   load      a frame's image, with the BEV augmentations (data/augment_bev.hpp) on the train split,
//             as the batch's images["bev"] [B, 1, H, W]
//   input     pixels / 255, optionally averaged over pool x pool blocks (data::bev_to_tensor),
//             or resampled to polar rings x sectors (data::bev_to_polar)
//   config    bev_input_options / bev_head read back what the recipe's run configuration stored
#include <algorithm>
#include <string>
#include <string_view>
#include <vector>

#include "mssplace/compose/circular_wrap.hpp"
#include "mssplace/compose/rotation_max.hpp"
#include "mssplace/core/geo.hpp"
#include "mssplace/data/augment_bev.hpp"
#include "mssplace/data/bev_raster.hpp"
#include "mssplace/data/kitti_bev.hpp"
#include "mssplace/data/kitti_bev_polar.hpp"
#include "mssplace/eval/frame_protocol.hpp"
#include "mssplace/eval/recall.hpp"
#include "mssplace/io/run_config.hpp"
#include "mssplace/layers/netvlad.hpp"
#include "mssplace/models/image_branch.hpp"
#include "mssplace/task/task.hpp"

namespace mssplace {

/// A BEV branch with any trunk and head (one "camera": the BEV image).
template <class Backbone, class Head>
using BevBranch = ImageBranch<Backbone, Head, Add<scalar_of_t<Backbone>>>;

/// The BEV trunk: ResNet18 (conv1..layer3) + lateral 1x1 256 on one channel, over 1, 2 or 4 turns of
/// the input (Options::backbone.rotations), with the polar sectors wrapped around (Options::wrap);
/// the state-dict keys are the plain trunk's.
template <class T = float>
using BevTrunk = CircularWrap<RotationMax<ResNet18FPN<1, 256, T>>>;
/// BevTrunk's output stride (conv1, max-pool, layer2, layer3): --polar-wrap is a multiple of it.
inline constexpr int bev_trunk_stride = 16;

/// `in` with an automatic polar wrap (polar_wrap < 0) made concrete: a quarter of the sectors
/// (90 degrees on each side) in whole feature columns of the trunk, so 32 of 128 sectors, and
/// 0 for a Cartesian input or too few sectors. Any other value is kept as given.
inline BevInputOptions resolve_polar_wrap(BevInputOptions in) {
  if (in.polar_wrap < 0) in.polar_wrap = in.polar() ? in.polar_sectors / 4 / bev_trunk_stride * bev_trunk_stride : 0;
  return in;
}

/// The default BEV model: BevTrunk + GeM.
template <class T = float>
struct BevModel : ImageBranch<BevTrunk<T>, GeM<T>, Add<T>> {
  using ImageBranch<BevTrunk<T>, GeM<T>, Add<T>>::ImageBranch;
  static constexpr index_t dim = 256;
};

/// The same trunk with a NetVLAD head (32 clusters, OPR's projection back to 256).
template <class T = float>
struct BevNetVladModel : ImageBranch<BevTrunk<T>, NetVLAD<256, 32, T>, Add<T>> {
  using ImageBranch<BevTrunk<T>, NetVLAD<256, 32, T>, Add<T>>::ImageBranch;
  static constexpr index_t dim = 256;
};

namespace detail {
/// Sets the `rotations` and `wrap` options wherever the nested trunk options have them.
template <class O>
void set_bev_trunk_options(O& o, const BevInputOptions& in, bool& rotations, bool& wrap) {
  if constexpr (requires { o.rotations; }) o.rotations = in.rotations, rotations = true;
  if constexpr (requires { o.wrap; }) o.wrap = in.polar_wrap, wrap = true;
  if constexpr (requires { o.backbone; }) set_bev_trunk_options(o.backbone, in, rotations, wrap);
}
}  // namespace detail

/// The model options for BEV input options: the trunk's rotations and polar wrap (a BevBranch whose
/// backbone has no such option accepts only rotations = 1 and wrap = 0). ValueError for turns of a
/// polar input, which are not turns of the scene (a polar image turns by shifting its sectors), and
/// for a wrap of a Cartesian one (its columns are no circle).
template <class M>
typename M::Options bev_model_options(const BevInputOptions& given) {
  const BevInputOptions in = resolve_polar_wrap(given);
  MSSPLACE_CHECK(in.rotations == 1 || in.rotations == 2 || in.rotations == 4, ValueError,
                 "bev: --rotations must be 1, 2 or 4, got ", in.rotations);
  MSSPLACE_CHECK(in.rotations == 1 || !in.polar(), ValueError, "bev: --rotations ", in.rotations,
                 " turns a Cartesian image; the polar input (--polar-rings ", in.polar_rings,
                 ") already turns with the heading: use --polar-rings 0 with --rotations, or --rotations 1");
  MSSPLACE_CHECK(in.polar_wrap == 0 || in.polar(), ValueError, "bev: --polar-wrap ", in.polar_wrap,
                 " wraps the sectors of a polar input: use it with --polar-rings > 0, or --polar-wrap 0");
  MSSPLACE_CHECK(in.polar_wrap <= in.polar_sectors / 2 || in.polar_wrap == 0, ValueError, "bev: --polar-wrap ", in.polar_wrap,
                 " is more than half of the ", in.polar_sectors, " sectors (use at most ", in.polar_sectors / 2, ")");
  MSSPLACE_CHECK(in.polar_wrap % bev_trunk_stride == 0, ValueError, "bev: --polar-wrap ", in.polar_wrap,
                 " is not a multiple of the trunk's stride ", bev_trunk_stride,
                 " (the wrapped sectors must be whole feature columns: use 16, 32, ...)");
  typename M::Options o{};
  bool rotations = false, wrap = false;
  detail::set_bev_trunk_options(o.backbone, in, rotations, wrap);
  MSSPLACE_CHECK(rotations || in.rotations == 1, ValueError, "bev: this model's backbone takes no rotations (got ", in.rotations, ")");
  MSSPLACE_CHECK(wrap || in.polar_wrap == 0, ValueError, "bev: this model's backbone takes no polar wrap (got ", in.polar_wrap, ")");
  return o;
}

/// The --head name and the task name of a BEV model (specialise it for another BevBranch).
template <class M>
struct bev_head_of;
template <class T>
struct bev_head_of<BevModel<T>> {
  static constexpr std::string_view head = "gem", task = "bev";
};
template <class T>
struct bev_head_of<BevNetVladModel<T>> {
  static constexpr std::string_view head = "netvlad", task = "bev-netvlad";
};

/// The frames of some sequences in memory, with positions kept apart between sequences: a bev task's source.
struct BevFrames {
  std::vector<data::Image8> images;
  std::vector<Position> positions;
  std::vector<std::string> sequence;  ///< per frame
  std::vector<index_t> frame;         ///< per frame: its index in its sequence
  std::vector<std::string> sequences; ///< the sequences these frames were taken from, in order
  std::string dataset = "kitti-bev";  ///< their layout: kitti-bev (BEV PNGs) or kitti (raw scans, rasterised)
  index_t holdout_block = 0;          ///< train split: > 0 when only every other block of query frames was held out
  index_t size() const { return static_cast<index_t>(images.size()); }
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

/// The configuration stored with BEV weights: what describe/eval need to feed the model the same inputs
/// (image size after pooling or polar resampling, pixels / 255, the pool) and where it came from.
inline void bev_run_config_into(io::RunConfig& rc, const BevInputOptions& in, std::string_view head,
                                const std::vector<std::string>& sequences, int width = 151, int height = 151,
                                const std::string& dataset = "kitti-bev", index_t holdout_block = 0) {
  rc.modality = "bev";
  const bool polar = in.polar();
  rc.image = io::ImageConfig{polar ? in.polar_rings : height / in.pool, polar ? in.polar_sectors : width / in.pool, {0.0}, {1.0}};
  rc.bev = {{"source", dataset == "kitti" ? "kitti-velodyne-rasterised" : "bevplace-density-png"}, {"width", width}, {"height", height}, {"pool", in.pool},
            {"polar_rings", in.polar_rings}, {"polar_sectors", in.polar_sectors}, {"rotations", in.rotations},
            {"polar_wrap", in.polar_wrap}, {"scale", "pixel/255"},
            {"raster", data::bev_options_to_json(data::BevRasterOptions{})}};  // for raw scans (describe --clouds)
  rc.dataset = dataset;
  std::string seqs;
  for (const auto& s : sequences) seqs += (seqs.empty() ? "" : ",") + s;
  rc.protocol = "bevplace (positives < 5 m); model selection on the held-out query " +
                (holdout_block > 0 ? "frames (every other block of " + std::to_string(holdout_block) + ")" : std::string("ranges")) +
                " of " + seqs;
  rc.extra = {{"head", std::string(head)}, {"sequences", sequences}};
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
  // rotations, polar_wrap: absent in weights written before --rotations / --polar-wrap (R = 1, no wrap)
  for (auto [key, field] : {std::pair{"polar_rings", &in.polar_rings}, std::pair{"polar_sectors", &in.polar_sectors},
                            std::pair{"rotations", &in.rotations}, std::pair{"polar_wrap", &in.polar_wrap}})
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

/// The bev task: its model (of any BEV head), the input it is fed and how a frame is loaded.
template <class M = BevModel<float>>
struct BevTask {
  static constexpr std::string_view name = bev_head_of<M>::task;
  using Model = M;
  using Source = BevFrames;
  static constexpr index_t dim = M::dim;
  static constexpr index_t default_chunk = 0;        // small images: one pass unless --chunk
  static constexpr FileKind files = FileKind::none;  // raw BEV images and scans: describe's bev path (bev_images)
  Model model;
  BevInputOptions input;
  data::BevAugmentOptions augment{};
  BevTask(const TaskSettings& s, Rng& init)
      : model(init, bev_model_options<M>(s.bev_input)), input(resolve_polar_wrap(s.bev_input)), augment(s.bev_augment) {}
  BevTask(const BevInputOptions& in, Rng& init) : model(init, bev_model_options<M>(in)), input(resolve_polar_wrap(in)) {}

  /// Frame `row` as images["bev"] [1, H, W] (augmented on the train split).
  data::PlaceSample load(const BevFrames& f, index_t row, Rng& rng, bool aug) const {
    data::Image8 img = f.images.at(static_cast<std::size_t>(row));
    if (aug) data::augment_bev(img, rng, augment);
    data::PlaceSample s;
    s.index = row;
    s.northing = f.positions.at(static_cast<std::size_t>(row)).northing;
    s.easting = f.positions[static_cast<std::size_t>(row)].easting;
    s.images["bev"] = bev_input(img, input);
    return s;
  }
  Var<float> forward(Context<float>& ctx, const data::PlaceBatch& b) {
    const auto it = b.images.find("bev");
    MSSPLACE_CHECK(it != b.images.end(), ValueError, "bev task: the batch has no \"bev\" images");
    return model.forward(ctx, ctx.input(it->second));
  }
  void run_config(io::RunConfig& rc, const BevFrames& train) const {
    const bool any = !train.images.empty();
    bev_run_config_into(rc, input, bev_head_of<M>::head, train.sequences, any ? train.images[0].width : 151,
                        any ? train.images[0].height : 151, train.dataset, train.holdout_block);
  }
  /// Descriptors [N, D] of images (eval mode), e.g. a sequence or a folder of PNGs.
  Tensor<float> describe(const std::vector<data::Image8>& images, index_t batch = 32) {
    return describe_bev(model, images, input, batch);
  }
};

/// Calls f(task) with a fresh bev task of the named head ("gem" or "netvlad"), initialised from seed.
template <class F>
decltype(auto) with_bev_task(const std::string& head, const BevInputOptions& in, std::uint64_t seed, F&& f) {
  Rng rng(seed);
  if (head == "netvlad") {
    BevTask<BevNetVladModel<float>> t(in, rng);
    return f(t);
  }
  MSSPLACE_CHECK(head == "gem", ValueError, "unknown bev head '", head, "' (expected gem or netvlad)");
  BevTask<BevModel<float>> t(in, rng);
  return f(t);
}

}  // namespace mssplace
