// The four MSSPlace branches as the trainer drives them: a backward pass
// reaches every trainable parameter, and a short run on the `tiny` synthetic
// world lifts the test AR@1 well above chance.
#include <doctest/doctest.h>

#include <filesystem>
#include <mssplace/train/unimodal.hpp>
#include <mssplace_app/synth/generate.hpp>

#include "support/testing.hpp"

using namespace mssplace;

namespace {
data::PlaceBatch toy_batch(Modality m, int b, const std::vector<std::string>& cams) {
  Rng rng(5);
  data::PlaceBatch pb;
  for (int i = 0; i < b; ++i) pb.idxs.push_back(i);
  if (m == Modality::lidar) {
    for (int i = 0; i < b; ++i) {
      Tensor<float> c({300, 3});
      for (index_t k = 0; k < c.numel(); ++k) c[k] = static_cast<float>(rng.uniform(-0.3, 0.3));
      pb.clouds.push_back(c);
    }
  } else if (m == Modality::text) {
    for (const auto& cam : cams)
      for (int i = 0; i < b; ++i) pb.texts[cam].push_back("house number " + std::to_string(i) + " with trees");
  } else {
    for (const auto& cam : cams) {
      Tensor<float> t({b, m == Modality::image ? 3 : 1, 48, 64});
      for (index_t k = 0; k < t.numel(); ++k) t[k] = static_cast<float>(rng.uniform(-1, 1));
      (m == Modality::image ? pb.images : pb.masks)[cam] = t;
    }
  }
  return pb;
}
}  // namespace

TEST_SUITE("train") {
  TEST_CASE("every branch: the gradient of a triplet loss reaches every trainable parameter") {
    const std::vector<std::string> cams{"stereo_centre", "mono_rear"};
    for (Modality m : {Modality::lidar, Modality::image, Modality::semantic, Modality::text}) {
      CAPTURE(modality_name(m));
      Rng rng(1);
      UnimodalModel model(m, cams, 0.02, rng);
      if (m == Modality::text) {
        std::vector<std::string> docs;
        for (int i = 0; i < 40; ++i) docs.push_back("house number " + std::to_string(i) + " with trees and cars " + std::to_string(i % 3));
        model.tfidf().fit(docs, 20);
      }
      Context<float> ctx(Mode::train, 3);
      auto emb = model.forward(ctx, toy_batch(m, 6, cams));
      CHECK(emb.dim(0) == 6);
      CHECK(emb.dim(1) == model.dim());
      // a loss touching every descriptor: margin large enough that all triplets are active
      TripletMarginLoss loss({.margin = 100.0});
      auto r = loss(emb, Triplets{{0, 1, 2, 3, 4, 5}, {1, 0, 3, 2, 5, 4}, {2, 3, 4, 5, 0, 1}});
      ctx.backward(r.loss);
      int params = 0, zero = 0;
      for (auto& [name, p] : named_parameters<float>(model)) {
        if (!p->trainable) continue;
        ++params;
        if (!(p->grad.defined() && p->grad.array().abs().maxCoeff() > 0)) {
          ++zero;
          MESSAGE("no gradient reached " << name);
        }
      }
      CHECK(params > 0);
      CHECK(zero == 0);
    }
  }

  TEST_CASE("train_unimodal on the tiny synthetic world: text AR@1 rises well above chance" * doctest::timeout(600)) {
    const auto dir = std::filesystem::temp_directory_path() / "mssplace_unimodal_test";
    std::filesystem::remove_all(dir);
    synth::generate_dataset((dir / "world").string(), synth::preset_config("tiny"), 3, true);
    UnimodalConfig c;
    c.modality = Modality::text;
    c.root = (dir / "world").string();
    c.cameras = data::camera_set("A", data::DatasetKind::oxford);
    c.epochs = 6;
    c.milestones = {5};
    c.out_dir = (dir / "out").string();
    c.progress = false;
    auto r = train_unimodal(c);
    const auto test = data::open_oxford(c.root, dataset_options(c, "test"), 0);
    const double chance = 1.0 / static_cast<double>(test.size());
    MESSAGE("text branch on the tiny world: best test AR@1 " << r.best_val_ar_at_1 << " after " << r.epochs
                                                              << " epochs (chance about " << chance << ")");
    CHECK(r.epochs == 6);
    CHECK(r.best_val_ar_at_1 > 10 * chance);
    CHECK(std::filesystem::exists(dir / "out" / "best.safetensors"));
    CHECK(std::filesystem::exists(dir / "out" / "tfidf.safetensors"));
    CHECK(std::filesystem::exists(dir / "out" / "log.jsonl"));
    // the saved best weights load strictly into a fresh branch
    Rng rng(9);
    UnimodalModel fresh(Modality::text, c.cameras, c.voxel, rng);
    io::load_state_dict(fresh, r.best_weights);
    std::filesystem::remove_all(dir);
  }
}
