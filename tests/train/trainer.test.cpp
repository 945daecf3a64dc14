// The trainer end to end on a small synthetic place-recognition task: rows are
// noisy observations of places on a route, driven on several tracks; the
// model (an MLP) must map observations of the same place close together.
#include <doctest/doctest.h>

#include <filesystem>
#include <fstream>
#include <mssplace/eval/recall.hpp>
#include <mssplace/layers/mlp.hpp>
#include <mssplace/optim/adam.hpp>
#include <mssplace/train/trainer.hpp>

using namespace mssplace;

namespace {
constexpr int kFeat = 16, kOut = 8;

struct Toy {
  std::vector<Position> pos;
  std::vector<eval::Place> places;
  Tensor<float> x;  // [N, kFeat]
};

// places every 20 m, each track sees each place with +-2 m offset; features are
// 8 informative dimensions (the place's code + small noise) and 8 nuisance
// dimensions of large variance that change on every visit (think lighting), so
// raw nearest-neighbour search is poor and the model must learn to ignore them.
Toy make_toy(int places, int tracks, std::uint64_t seed, double noise) {
  Rng code_rng(1234);  // the places' "appearance" is the same world for every split
  std::vector<float> codes(static_cast<std::size_t>(places * kFeat));
  for (auto& c : codes) c = static_cast<float>(code_rng.normal());
  Rng rng(seed);
  Toy t;
  t.x = Tensor<float>::empty({static_cast<index_t>(places * tracks), kFeat});
  index_t r = 0;
  for (int k = 0; k < tracks; ++k)
    for (int p = 0; p < places; ++p, ++r) {
      Position q{20.0 * p + rng.uniform(-2, 2), rng.uniform(-2, 2)};
      t.pos.push_back(q);
      t.places.push_back({"track" + std::to_string(k), q.northing, q.easting, true});
      for (int f = 0; f < kFeat; ++f)
        t.x.at(r, f) = f < kFeat / 2 ? codes[static_cast<std::size_t>(p * kFeat + f)] + static_cast<float>(noise * rng.normal())
                                     : static_cast<float>(3.0 * rng.normal());
    }
  return t;
}

using Model = MLP<kFeat, 32, kOut>;
struct Batch {
  Tensor<float> x;
};

TrainingHooks<Batch> hooks(Model& model, const Toy& train, const Toy& test) {
  TrainingHooks<Batch> h;
  h.load = [&train](const std::vector<index_t>& rows, Rng& rng) {
    Batch b{Tensor<float>::empty({static_cast<index_t>(rows.size()), kFeat})};
    for (std::size_t i = 0; i < rows.size(); ++i)
      for (int f = 0; f < kFeat; ++f)  // a little augmentation noise, drawn from the epoch/batch generator
        b.x.at(static_cast<index_t>(i), f) = train.x.at(rows[i], f) + static_cast<float>(0.05 * rng.normal());
    return b;
  };
  h.forward = [&model](Context<float>& ctx, const Batch& b) { return model.forward(ctx, ctx.input(b.x)); };
  h.validate = [&model, &test]() {
    Context<float> ctx(Mode::eval);
    NoGradGuard<float> ng(ctx);
    auto d = model.forward(ctx, ctx.input(test.x)).value().clone();
    return eval::evaluate(test.places, d).ar_at(1);
  };
  return h;
}

std::vector<float> weights(Model& m) {
  std::vector<float> w;
  for (auto& [n, p] : named_parameters<float>(m)) {
    (void)n;
    auto v = p->value.to_vector();
    w.insert(w.end(), v.begin(), v.end());
  }
  return w;
}
}  // namespace

TEST_SUITE("train") {
  TEST_CASE("trainer: validation AR@1 rises well above chance, log.jsonl and checkpoints written") {
    const Toy train = make_toy(100, 3, 1, 0.3), test = make_toy(100, 2, 2, 0.3);
    Rng init(3);
    Model model(init);
    optim::Adam<float> adam(model, {.lr = 3e-3, .weight_decay = 1e-4});
    const auto dir = std::filesystem::temp_directory_path() / "mssplace_trainer_test";
    std::filesystem::remove_all(dir);
    Trainer trainer(model, adam, DynamicBatchSize({.initial = 8, .limit = 32}), BatchHardMiner{},
                    TripletMarginLoss<>{}, TrainerOptions{.epochs = 20, .milestones = {15}, .out_dir = dir.string(), .progress = false});
    auto h = hooks(model, train, test);
    const double before = h.validate();
    const double raw = eval::evaluate(test.places, test.x).ar_at(1);
    trainer.fit(train.pos, h);
    const double after = trainer.history().back().val_ar_at_1;
    MESSAGE("AR@1 raw features " << raw << ", untrained " << before << ", trained " << after << " (chance ~ 1/100)");
    CHECK(after > 0.35);  // chance is 0.01, raw features ~0.03
    CHECK(after > raw + 0.25);
    CHECK(after > before + 0.25);
    CHECK(trainer.history().front().loss > trainer.history().back().loss);
    CHECK(trainer.history().back().lr == doctest::Approx(3e-4));  // milestone 15
    std::ifstream log(dir / "log.jsonl");
    int lines = 0;
    for (std::string l; std::getline(log, l);) {
      auto j = nlohmann::json::parse(l);
      for (const char* k : {"epoch", "loss", "non_zero_rate", "batch_size", "lr", "val_ar_at_1"}) CHECK(j.contains(k));
      ++lines;
    }
    CHECK(lines == 20);
    CHECK(std::filesystem::exists(dir / "best.safetensors"));
    CHECK(std::filesystem::exists(dir / "last.safetensors"));
    Rng r2(99);
    Model reloaded(r2);
    io::load_state_dict(reloaded, (dir / "best.safetensors").string());  // strict names and shapes
    std::filesystem::remove_all(dir);
  }

  TEST_CASE("trainer: resuming from a checkpoint continues the same run exactly") {
    const Toy train = make_toy(40, 3, 5, 0.8), test = make_toy(40, 2, 6, 0.8);
    const auto dir = std::filesystem::temp_directory_path() / "mssplace_resume_test";
    std::filesystem::remove_all(dir);
    auto run = [&](int epochs, bool resume, const std::string& out) {
      Rng init(3);
      auto model = std::make_unique<Model>(init);
      optim::Adam<float> adam(*model, {.lr = 3e-3, .weight_decay = 1e-4});
      Trainer trainer(*model, adam, DynamicBatchSize({.initial = 8, .limit = 32}), BatchHardMiner{}, TripletMarginLoss<>{},
                      TrainerOptions{.epochs = epochs, .out_dir = out, .progress = false});
      if (resume) trainer.resume(out + "/last");
      trainer.fit(train.pos, hooks(*model, train, test));
      return std::make_pair(weights(*model), trainer.batch_size());
    };
    auto full = run(4, false, (dir / "a").string());
    run(2, false, (dir / "b").string());
    auto resumed = run(4, true, (dir / "b").string());
    CHECK(full.second == resumed.second);
    CHECK(full.first == resumed.first);  // bit-identical weights
    std::filesystem::remove_all(dir);
  }

  TEST_CASE("trainer: a NaN loss stops training with the epoch and batch in the message") {
    Toy train = make_toy(30, 2, 1, 0.5), test = make_toy(30, 2, 2, 0.5);
    for (index_t i = 0; i < train.x.numel(); ++i) train.x[i] = std::nanf("");
    Rng init(3);
    Model model(init);
    optim::Adam<float> adam(model);
    Trainer trainer(model, adam, FixedBatchSize{8}, BatchHardMiner{}, TripletMarginLoss<>{},
                    TrainerOptions{.epochs = 1, .progress = false});
    try {
      trainer.fit(train.pos, hooks(model, train, test));
      FAIL("expected an error");
    } catch (const Error& e) {
      INFO(std::string(e.what()));
      CHECK(std::string(e.what()).find("epoch 1, batch 1") != std::string::npos);
    }
  }

  TEST_CASE("trainer: checkpoint_every saves mid-epoch, and a run stopped mid-epoch resumes to bitwise the same weights") {
    const Toy train = make_toy(40, 3, 5, 0.8), test = make_toy(40, 2, 6, 0.8);
    const auto dir = std::filesystem::temp_directory_path() / "mssplace_midepoch_test";
    std::filesystem::remove_all(dir);
    // stop_at > 0: the load hook throws at that global batch (a crash mid-epoch)
    auto run = [&](const std::string& out, bool resume, int stop_at) {
      Rng init(3);
      auto model = std::make_unique<Model>(init);
      optim::Adam<float> adam(*model, {.lr = 3e-3, .weight_decay = 1e-4});
      Trainer trainer(*model, adam, DynamicBatchSize({.initial = 8, .limit = 32}), BatchHardMiner{}, TripletMarginLoss<>{},
                      TrainerOptions{.epochs = 3, .out_dir = out, .progress = false, .checkpoint_every = 4});
      if (resume) trainer.resume(out + "/last");
      auto h = hooks(*model, train, test);
      int calls = 0;
      auto load = h.load;
      h.load = [&](const std::vector<index_t>& rows, Rng& rng) {
        if (++calls == stop_at) throw std::runtime_error("crash");
        return load(rows, rng);
      };
      try {
        trainer.fit(train.pos, h);
      } catch (const std::runtime_error&) {
      }
      return std::make_tuple(weights(*model), trainer.epoch(), trainer.step_in_epoch());
    };
    const auto full = run((dir / "a").string(), false, 0);
    std::ifstream la0(dir / "a/log.jsonl");
    std::string first;
    std::getline(la0, first);
    const int n1 = nlohmann::json::parse(first)["batches"].get<int>();
    const auto stopped = run((dir / "b").string(), false, n1 + 7);  // batch 7 of epoch 2 crashes
    const auto st = io::SafeTensors::load((dir / "b/last.train.safetensors").string());
    MESSAGE("stopped in epoch " << std::get<1>(stopped) + 1 << " after batch " << std::get<2>(stopped));
    CHECK(st.metadata.at("epoch") == std::to_string(std::get<1>(stopped)));
    const long step = std::stol(st.metadata.at("step"));
    CHECK(std::get<1>(stopped) == 1);
    CHECK(std::get<2>(stopped) == 6);
    CHECK(step == 4);  // a mid-epoch checkpoint: the last multiple of 4 before the crash
    // A stale weights file (as if killed between the two writes) does not matter: resume reads one file.
    std::filesystem::copy_file(dir / "a/best.safetensors", dir / "b/last.safetensors",
                               std::filesystem::copy_options::overwrite_existing);
    const auto resumed = run((dir / "b").string(), true, 0);
    CHECK(std::get<0>(full) == std::get<0>(resumed));  // bit-identical
    std::ifstream la(dir / "a/log.jsonl"), lb(dir / "b/log.jsonl");
    for (std::string x, y; std::getline(la, x);) {
      REQUIRE(std::getline(lb, y));
      CHECK(nlohmann::json::parse(x)["loss"] == nlohmann::json::parse(y)["loss"]);
    }
    std::filesystem::remove_all(dir);
  }

  TEST_CASE("trainer: resuming from a checkpoint of another model is a clear error") {
    const Toy train = make_toy(20, 2, 5, 0.8), test = make_toy(20, 2, 6, 0.8);
    const auto dir = std::filesystem::temp_directory_path() / "mssplace_othermodel_test";
    std::filesystem::remove_all(dir);
    {
      Rng init(3);
      MLP<kFeat, 16, kOut> other(init);
      optim::Adam<float> adam(other);
      std::filesystem::create_directories(dir);
      save_training_checkpoint((dir / "last").string(), other, adam, RunPosition{.epoch = 1}, 1);
    }
    Rng init(3);
    Model model(init);
    optim::Adam<float> adam(model);
    Trainer trainer(model, adam, FixedBatchSize{8}, BatchHardMiner{}, TripletMarginLoss<>{},
                    TrainerOptions{.epochs = 2, .out_dir = dir.string(), .progress = false});
    CHECK_THROWS_WITH_AS(trainer.resume((dir / "last").string()), doctest::Contains("last.train.safetensors"), IoError);
    std::filesystem::remove_all(dir);
  }
}
