// The built-in tasks as the trainer drives them: a backward pass reaches every
// trainable parameter of each task's model, and the registry dispatches by name.
#include <doctest/doctest.h>

#include <mssplace/loss/triplet_margin.hpp>
#include <mssplace/optim/param_list.hpp>
#include <mssplace/task/registry.hpp>

#include "support/testing.hpp"

using namespace mssplace;

namespace {
data::PlaceBatch toy_batch(std::string_view m, int b, const std::vector<std::string>& cams) {
  Rng rng(5);
  data::PlaceBatch pb;
  for (int i = 0; i < b; ++i) pb.idxs.push_back(i);
  if (m == "lidar") {
    for (int i = 0; i < b; ++i) {
      Tensor<float> c({300, 3});
      for (index_t k = 0; k < c.numel(); ++k) c[k] = static_cast<float>(rng.uniform(-0.3, 0.3));
      pb.clouds.push_back(c);
    }
  } else if (m.starts_with("bev")) {
    Tensor<float> t({b, 1, 48, 64});
    for (index_t k = 0; k < t.numel(); ++k) t[k] = static_cast<float>(rng.uniform(0, 1));
    pb.images["bev"] = t;
  } else if (m == "text") {
    for (const auto& cam : cams)
      for (int i = 0; i < b; ++i) pb.texts[cam].push_back("house number " + std::to_string(i) + " with trees");
  } else {
    for (const auto& cam : cams) {
      Tensor<float> t({b, m == "image" ? 3 : 1, 48, 64});
      for (index_t k = 0; k < t.numel(); ++k) t[k] = static_cast<float>(rng.uniform(-1, 1));
      (m == "image" ? pb.images : pb.masks)[cam] = t;
    }
  }
  return pb;
}
}  // namespace

TEST_SUITE("task") {
  TEST_CASE("every branch: the gradient of a triplet loss reaches every trainable parameter") {
    const std::vector<std::string> cams{"stereo_centre", "mono_rear"};
    for (const std::string& m : task_names(BuiltinTasks{}, false)) with_task(BuiltinTasks{}, m, [&]<class Tk>(std::type_identity<Tk>) {
      CAPTURE(m);
      Rng rng(1);
      Tk task({.cameras = cams, .voxel = 0.02}, rng);
      if constexpr (std::is_same_v<Tk, TextTask>) {
        std::vector<std::string> docs;
        for (int i = 0; i < 40; ++i) docs.push_back("house number " + std::to_string(i) + " with trees and cars " + std::to_string(i % 3));
        task.tfidf.fit(docs, 20);
      }
      Context<float> ctx(Mode::train, 3);
      auto emb = task.forward(ctx, toy_batch(m, 6, cams));
      CHECK(emb.dim(0) == 6);
      CHECK(emb.dim(1) == Tk::dim);
      // a loss touching every descriptor: margin large enough that all triplets are active
      TripletMarginLoss loss({.margin = 100.0});
      auto r = loss(emb, Triplets{{0, 1, 2, 3, 4, 5}, {1, 0, 3, 2, 5, 4}, {2, 3, 4, 5, 0, 1}});
      ctx.backward(r.loss);
      int params = 0, zero = 0;
      for (auto& [name, p] : named_parameters<float>(task.model)) {
        if (!p->trainable) continue;
        ++params;
        if (!(p->grad.defined() && p->grad.array().abs().maxCoeff() > 0)) {
          ++zero;
          MESSAGE("no gradient reached " << name);
        }
      }
      CHECK(params > 0);
      CHECK(zero == 0);
    });
  }


  TEST_CASE("the registry: names, aliases and an unknown modality") {
    CHECK(task_names(BuiltinTasks{}) ==
          std::vector<std::string>{"lidar", "cloud", "image", "semantic", "text", "bev", "bev-netvlad"});
    CHECK(with_task(BuiltinTasks{}, "bev-netvlad", []<class Tk>(std::type_identity<Tk>) {
            return std::is_same_v<Tk, BevTask<BevNetVladModel<float>>> && !reads_place_dataset<Tk>;
          }));
    CHECK(with_task(BuiltinTasks{}, "cloud", []<class Tk>(std::type_identity<Tk>) { return std::string(Tk::name); }) == "lidar");
    CHECK(with_task(BuiltinTasks{}, "text", []<class Tk>(std::type_identity<Tk>) { return Tk::dim; }) == 128);
    CHECK_THROWS_WITH_AS(with_task(BuiltinTasks{}, "radar", []<class Tk>(std::type_identity<Tk>) {}),
                         "unknown modality 'radar' (expected lidar, image, semantic, text, bev or bev-netvlad)", ValueError);
  }
}
