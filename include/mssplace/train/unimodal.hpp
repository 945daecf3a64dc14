#pragma once
// Unimodal training of one MSSPlace branch on an OpenPlaceRecognition-layout
// dataset (reference §8.1: the paper trains each branch alone and
// concatenates them afterwards). Modalities:
//   lidar    MinkLoc3Dv2 on quantised clouds (voxel 0.01 for Oxford-like [-1, 1] clouds)
//   image    ResNet18 trunk + lateral 1x1 + GeM, cameras summed (ImageModel)
//   semantic the same on one-channel masks (SemanticModel)
//   text     TF-IDF + PCA (fitted on the training descriptions, 128 components) then the
//            128 -> 128 -> 128 MLP per camera, summed (TextTfidf)
// Per epoch the descriptors of the validation split are computed and AR@1 is
// evaluated with the OpenPlaceRecognition protocol (eval/recall.hpp); best and
// last checkpoints go to out_dir (weights with PyTorch names; the text branch
// also writes out_dir/tfidf.safetensors).
#include <cmath>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "mssplace/data/augment_cloud.hpp"
#include "mssplace/data/augment_image.hpp"
#include "mssplace/data/nclt.hpp"
#include "mssplace/data/batch_slice.hpp"
#include "mssplace/data/oxford.hpp"
#include "mssplace/eval/recall.hpp"
#include "mssplace/io/run_config.hpp"
#include "mssplace/models/image_branch.hpp"
#include "mssplace/models/minkloc3d.hpp"
#include "mssplace/models/text_model.hpp"
#include "mssplace/optim/adam.hpp"
#include "mssplace/sparse/quantize.hpp"
#include "mssplace/sparse/sparse_tensor.hpp"
#include "mssplace/text/tfidf_pca.hpp"
#include "mssplace/train/trainer.hpp"

namespace mssplace {

enum class Modality { lidar, image, semantic, text };

inline Modality parse_modality(const std::string& s) {
  if (s == "lidar" || s == "cloud") return Modality::lidar;
  if (s == "image") return Modality::image;
  if (s == "semantic") return Modality::semantic;
  if (s == "text") return Modality::text;
  fail<ValueError>("unknown modality '", s, "' (expected lidar, image, semantic or text)");
}
inline const char* modality_name(Modality m) {
  switch (m) {
    case Modality::lidar: return "lidar";
    case Modality::image: return "image";
    case Modality::semantic: return "semantic";
    case Modality::text: return "text";
  }
  return "?";
}

struct UnimodalConfig {
  Modality modality = Modality::lidar;
  std::string root;                                ///< dataset root (train.csv, test.csv, tracks)
  std::string dataset = "oxford";                  ///< layout of root: oxford or nclt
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
};

struct UnimodalResult {
  double best_val_ar_at_1 = -1;
  int epochs = 0;
  index_t dim = 0;
  std::string best_weights, last_weights;
  std::vector<EpochLog> history;
  Tensor<float> best_val_descriptors;  ///< [N, D] of the validation split at the best epoch (saves a re-run)
};

namespace detail {

inline std::vector<Position> positions_of(const data::PlaceDataset& ds) {
  const Tensor<double> u = ds.utms();
  std::vector<Position> p;
  for (index_t i = 0; i < ds.size(); ++i) p.push_back({u.at(i, 0), u.at(i, 1)});
  return p;
}
inline std::vector<eval::Place> places_of(const data::PlaceDataset& ds) {
  std::vector<eval::Place> out;
  const Tensor<double> u = ds.utms();
  for (index_t i = 0; i < ds.size(); ++i) {
    const auto s = ds.row(i);
    out.push_back({s.track, u.at(i, 0), u.at(i, 1), s.in_query});
  }
  return out;
}

// One batch of the chosen modality, augmented (train) or not (eval).
inline data::PlaceBatch load_batch(const data::PlaceDataset& ds, Modality m, const std::vector<std::string>& cams,
                                   const std::vector<index_t>& rows, Rng& rng, bool augment) {
  std::vector<data::PlaceSample> samples;
  samples.reserve(rows.size());
  for (index_t i : rows) {
    data::PlaceSample s;
    s.index = i;
    if (m == Modality::lidar) {
      s.cloud = ds.load_cloud(i);
      if (augment) data::augment_cloud(s.cloud, rng);
    } else if (m == Modality::image) {
      for (const auto& c : cams) {
        auto img = ds.load_image(i, c);
        if (augment) data::augment_image(img, rng);
        s.images[c] = data::image_to_tensor(img);
      }
    } else if (m == Modality::semantic) {
      for (const auto& c : cams) {
        auto mask = ds.load_mask(i, c);
        if (augment) data::augment_mask(mask, rng);
        s.masks[c] = data::mask_to_tensor(mask);
      }
    } else {
      s.texts = ds.get(i).texts;
    }
    samples.push_back(std::move(s));
  }
  auto b = data::collate(samples);
  if (m == Modality::lidar && augment) data::augment_cloud_batch(b.clouds, rng);
  return b;
}

}  // namespace detail

/// A branch of one modality with its forward over a PlaceBatch (and, for text, the fitted TF-IDF+PCA).
class UnimodalModel {
 public:
  UnimodalModel(Modality m, std::vector<std::string> cams, double voxel, Rng& rng) : m_(m), cams_(std::move(cams)), voxel_(voxel) {
    switch (m) {
      case Modality::lidar: cloud_ = std::make_unique<MinkLoc3Dv2<float>>(rng); break;
      case Modality::image: image_ = std::make_unique<ImageModel<float>>(rng); break;
      case Modality::semantic: semantic_ = std::make_unique<SemanticModel<float>>(rng); break;
      case Modality::text: text_ = std::make_unique<TextTfidf<float>>(rng); break;
    }
  }
  Modality modality() const { return m_; }
  index_t dim() const { return m_ == Modality::text ? 128 : 256; }
  text::TfidfPca& tfidf() { return tfidf_; }

  Var<float> forward(Context<float>& ctx, const data::PlaceBatch& b) {
    switch (m_) {
      case Modality::lidar: {
        std::vector<sparse::QuantizedCloud<3, float>> q;
        for (std::size_t i = 0; i < b.clouds.size(); ++i)
          q.push_back(sparse::quantize<3>(b.clouds[i], Tensor<float>::full({b.clouds[i].dim(0), 1}, 1.0f), voxel_,
                                          static_cast<int>(i)));
        auto [coords, feats] = sparse::collate(q);
        return cloud_->forward(ctx, sparse::make_sparse<3>(ctx, coords, feats));
      }
      case Modality::image: return image_->forward(ctx, inputs(ctx, b.images));
      case Modality::semantic: return semantic_->forward(ctx, inputs(ctx, b.masks));
      case Modality::text: {
        std::vector<Var<float>> xs;
        for (const auto& c : cams_) xs.push_back(ctx.input(text_features(b.texts.at(c))));
        return text_->forward(ctx, xs);
      }
    }
    fail<Error>("UnimodalModel: bad modality");
  }

  /// [N, 128] TF-IDF + PCA features, zero-padded when fewer components could be fitted.
  Tensor<float> text_features(const std::vector<std::string>& docs) const {
    Tensor<float> y = tfidf_.transform_f32(docs);
    if (y.dim(1) == 128) return y;
    Tensor<float> out({y.dim(0), 128});
    for (index_t i = 0; i < y.dim(0); ++i)
      for (index_t k = 0; k < y.dim(1); ++k) out.at(i, k) = y.at(i, k);
    return out;
  }

  template <class V>
  void visit_parameters(V& v) {
    if (cloud_) cloud_->visit_parameters(v);
    if (image_) image_->visit_parameters(v);
    if (semantic_) semantic_->visit_parameters(v);
    if (text_) text_->visit_parameters(v);
  }

 private:
  std::vector<Var<float>> inputs(Context<float>& ctx, const std::map<std::string, Tensor<float>>& m) const {
    std::vector<Var<float>> xs;
    for (const auto& c : cams_) {
      auto it = m.find(c);
      MSSPLACE_CHECK(it != m.end(), ValueError, "UnimodalModel: batch has no input for camera ", c);
      xs.push_back(ctx.input(it->second));
    }
    return xs;
  }
  Modality m_;
  std::vector<std::string> cams_;
  double voxel_;
  std::unique_ptr<MinkLoc3Dv2<float>> cloud_;
  std::unique_ptr<ImageModel<float>> image_;
  std::unique_ptr<SemanticModel<float>> semantic_;
  std::unique_ptr<TextTfidf<float>> text_;
  text::TfidfPca tfidf_;
};

inline data::PlaceDatasetOptions dataset_options(const UnimodalConfig& c, const std::string& subset) {
  data::PlaceDatasetOptions o;
  o.subset = subset;
  o.cameras = c.cameras;
  o.clouds = c.modality == Modality::lidar;
  o.images = c.modality == Modality::image;
  o.masks = c.modality == Modality::semantic;
  o.texts = c.modality == Modality::text;
  return o;
}

/// The split `subset` of the dataset at c.root in c.dataset's layout (oxford or nclt).
inline data::PlaceDataset open_dataset(const UnimodalConfig& c, const std::string& subset) {
  if (c.dataset == "nclt") return data::open_nclt(c.root, dataset_options(c, subset));
  MSSPLACE_CHECK(c.dataset == "oxford", ValueError, "unknown dataset '", c.dataset, "' for ", modality_name(c.modality),
                 " training (expected oxford or nclt)");
  return data::open_oxford(c.root, dataset_options(c, subset), 0);
}

/// Descriptors [N, D] of every row of ds (eval mode, no augmentation, no tape).
inline Tensor<float> describe(UnimodalModel& model, const data::PlaceDataset& ds, const std::vector<std::string>& cams,
                              index_t batch = 32) {
  return eval::compute_descriptors(ds.size(), [&](index_t b, index_t e) {
    std::vector<index_t> rows;
    for (index_t i = b; i < e; ++i) rows.push_back(i);
    Rng rng(0);
    auto pb = detail::load_batch(ds, model.modality(), cams, rows, rng, false);
    Context<float> ctx(Mode::eval);
    NoGradGuard<float> ng(ctx);
    return model.forward(ctx, pb).value().clone();
  }, batch);
}

/// The configuration written into the branch's weights (describe / eval / infer read it back).
inline io::RunConfig run_config(const UnimodalConfig& c, const data::PlaceDataset& train_ds) {
  io::RunConfig r;
  r.modality = modality_name(c.modality);
  r.dataset = c.dataset.empty() ? "oxford" : c.dataset;
  r.protocol = "opr-ar@n (val split '" + c.val_subset + "', 25 m)";
  if (c.modality != Modality::lidar) r.cameras = c.cameras;
  if (c.modality == Modality::lidar) r.voxel = c.voxel;
  if ((c.modality == Modality::image || c.modality == Modality::semantic) && train_ds.size() > 0 && !c.cameras.empty()) {
    const auto img = c.modality == Modality::image ? train_ds.load_image(0, c.cameras[0]) : train_ds.load_mask(0, c.cameras[0]);
    io::ImageConfig ic{img.height, img.width, {}, {}};
    if (c.modality == Modality::image) {  // data::image_to_tensor: (pixel / 255 - mean) / std
      for (int k = 0; k < 3; ++k) {  // the float constants as the decimals they stand for (0.485, not 0.48500001)
        ic.mean.push_back(std::round(double(data::imagenet_mean[k]) * 1e6) / 1e6);
        ic.std.push_back(std::round(double(data::imagenet_std[k]) * 1e6) / 1e6);
      }
    } else {  // data::mask_to_tensor: class id / 255
      ic.mean = {0.0};
      ic.std = {1.0};
    }
    r.image = ic;
  }
  if (c.modality == Modality::text) r.extra["tfidf"] = "tfidf.safetensors";
  return r;
}

/// describe() with the rows split over the ranks and the descriptors gathered (every rank gets all of them).
inline Tensor<float> describe_sharded(UnimodalModel& model, const data::PlaceDataset& ds,
                                      const std::vector<std::string>& cams, index_t batch, Collective& comm) {
  if (comm.size() == 1) return describe(model, ds, cams, batch);
  const Slice mine = rank_slice(ds.size(), comm.size(), comm.rank());
  Tensor<float> local = eval::compute_descriptors(mine.size(), [&](index_t b, index_t e) {
    std::vector<index_t> rows;
    for (index_t i = mine.begin + b; i < mine.begin + e; ++i) rows.push_back(i);
    Rng rng(0);
    auto pb = detail::load_batch(ds, model.modality(), cams, rows, rng, false);
    Context<float> ctx(Mode::eval);
    NoGradGuard<float> ng(ctx);
    return model.forward(ctx, pb).value().clone();
  }, batch);
  std::vector<index_t> counts;
  for (int r = 0; r < comm.size(); ++r) counts.push_back(rank_slice(ds.size(), comm.size(), r).size());
  Tensor<float> all({ds.size(), model.dim()});
  MSSPLACE_CHECK(local.numel() == mine.size() * model.dim(), ShapeError, "describe_sharded: rank ", comm.rank(),
                 " computed ", local.shape().str(), " descriptors for ", mine.size(), " rows");
  comm.allgather_rows(local.data(), all.data(), counts, model.dim());
  return all;
}

/// A hash of everything that must be the same on every rank of a run: the
/// configuration (less the resume prefix and the communicator) and the rows of both splits.
inline std::uint64_t run_hash(const UnimodalConfig& c, const data::PlaceDataset& train, const data::PlaceDataset& val) {
  std::string s = std::string(modality_name(c.modality)) + "|" + c.root + "|" + c.val_subset;
  for (const auto& cam : c.cameras) s += "|" + cam;
  for (double v : {c.voxel, c.lr, c.weight_decay, static_cast<double>(c.epochs), static_cast<double>(c.batch_size),
                   static_cast<double>(c.batch_limit), static_cast<double>(c.dynamic_batch), static_cast<double>(c.augment),
                   static_cast<double>(c.seed), static_cast<double>(c.max_batches_per_epoch), static_cast<double>(c.chunk),
                   static_cast<double>(c.validate_every), static_cast<double>(c.text_components)})
    s += "|" + std::to_string(v);
  for (int m : c.milestones) s += "|m" + std::to_string(m);
  for (const auto* ds : {&train, &val})
    for (index_t i = 0; i < ds->size(); ++i) {
      const auto& r = ds->row(i);
      s += "|" + r.track + "," + r.cloud_path + "," + std::to_string(r.northing) + "," + std::to_string(r.easting);
      for (const auto& [cam, ts] : r.image_ts) s += "," + cam + "=" + ts;
    }
  std::uint64_t h = 1469598103934665603ULL;  // FNV-1a
  for (unsigned char ch : s) h = (h ^ ch) * 1099511628211ULL;
  return h;
}

/// Trains one branch; returns the best validation AR@1 and where the checkpoints are.
inline UnimodalResult train_unimodal(const UnimodalConfig& c) {
  const auto train_ds = open_dataset(c, "train");
  const auto val_ds = open_dataset(c, c.val_subset);
  const std::uint64_t hash = run_hash(c, train_ds, val_ds);
  if (c.collective) check_ranks_agree(*c.collective, hash);  // before anything is written
  Rng init(c.seed);
  UnimodalModel model(c.modality, c.cameras, c.voxel, init);
  if (c.modality == Modality::image && !c.init_weights.empty())
    fail<ValueError>("train: --init-weights for the image trunk: convert the checkpoint first (tools/convert_checkpoint.py) and pass it through ImageBranch options");
  if (c.modality == Modality::text && !c.resume.empty()) {
    const auto p = std::filesystem::path(c.resume).parent_path() / "tfidf.safetensors";
    model.tfidf() = text::TfidfPca::load(p.string());
  } else if (c.modality == Modality::text) {
    std::vector<std::string> docs;
    for (index_t i = 0; i < train_ds.size(); ++i)
      for (const auto& [cam, t] : train_ds.get(i).texts) docs.push_back(t);
    // PCA can give at most min(documents, vocabulary) components; a small corpus
    // (the synthetic world) gets fewer than 128 and text_features zero-pads them.
    text::TfidfVectorizer vocab;
    vocab.fit(docs);
    const index_t k = std::min({c.text_components, vocab.n_features(), static_cast<index_t>(docs.size())});
    model.tfidf().fit(docs, k);
    if (!c.out_dir.empty() && (!c.collective || c.collective->rank() == 0)) {
      std::filesystem::create_directories(c.out_dir);
      model.tfidf().save(c.out_dir + "/tfidf.safetensors");
    }
  }
  optim::Adam<float> adam(model, {.lr = c.lr, .weight_decay = c.weight_decay});
  const auto places = detail::places_of(val_ds);
  TrainingHooks<data::PlaceBatch> hooks;
  hooks.load = [&](const std::vector<index_t>& rows, Rng& rng) {
    return detail::load_batch(train_ds, c.modality, c.cameras, rows, rng, c.augment);
  };
  hooks.forward = [&](Context<float>& ctx, const data::PlaceBatch& b) { return model.forward(ctx, b); };
  hooks.slice = [](const data::PlaceBatch& b, index_t begin, index_t end) { return data::slice_batch(b, begin, end); };
  UnimodalResult r;
  // The trainer keeps `best` on a strict improvement; keep that epoch's descriptors the same way.
  hooks.validate = [&]() {
    Tensor<float> d = describe_sharded(model, val_ds, c.cameras, c.eval_batch,
                                       c.collective ? *c.collective : local_collective());
    const double ar = eval::evaluate(places, d).ar_at(1);
    if (ar > r.best_val_ar_at_1) r.best_val_ar_at_1 = ar, r.best_val_descriptors = std::move(d);
    return ar;
  };
  TrainerOptions to{.epochs = c.epochs, .milestones = c.milestones, .seed = c.seed, .out_dir = c.out_dir,
                    .progress = c.progress, .progress_sink = c.progress_sink, .max_batches_per_epoch = c.max_batches_per_epoch,
                    .label = std::string(modality_name(c.modality)), .validate_every = c.validate_every,
                    .metadata = {{io::RunConfig::metadata_key, run_config(c, train_ds).to_json().dump()}},

                    .chunk = c.chunk, .checkpoint_every = c.checkpoint_every, .collective = c.collective,
                    .run_hash = hash, .prefetch = c.prefetch};
  auto finish = [&](auto& trainer) {
    if (!c.resume.empty()) trainer.resume(c.resume);
    trainer.fit(detail::positions_of(train_ds), hooks);
    // a resumed run's best may predate this process: then there are no matching descriptors
    if (r.best_val_ar_at_1 != trainer.best_val()) r.best_val_descriptors = Tensor<float>();
    r.best_val_ar_at_1 = trainer.best_val();
    r.epochs = trainer.epoch();
    r.history = trainer.history();
  };
  with_batch_size_policy(c.dynamic_batch, c.batch_size, c.batch_limit, [&](auto bs) {
    Trainer trainer(model, adam, bs, BatchHardMiner{}, TripletMarginLoss<>{}, to);
    finish(trainer);
  });
  r.dim = model.dim();
  if (!c.out_dir.empty()) {
    r.best_weights = c.out_dir + "/best.safetensors";
    r.last_weights = c.out_dir + "/last.safetensors";
  }
  return r;
}

}  // namespace mssplace
