// The minimal custom policies shown in docs/policies.md, compiled and trained
// together: one type per slot (miner, loss, batch size, optimiser; then distance,
// masks, sampler and schedule as well), each a few
// lines, plugged into the Trainer on a toy place-recognition task (16
// features: 8 encode the place, 8 are per-visit nuisance). Keep the snippets in
// the doc and the code here identical.
#include <doctest/doctest.h>

#include <cmath>
#include <numbers>

#include <mssplace/eval/recall.hpp>
#include <mssplace/layers/mlp.hpp>
#include <mssplace/ops/activation.hpp>
#include <mssplace/ops/elementwise.hpp>
#include <mssplace/optim/param_list.hpp>
#include <mssplace/train/policies.hpp>
#include <mssplace/train/trainer.hpp>

namespace ms = mssplace;

namespace {
// [doc:miner] hardest positive, a random negative (drawn with a fixed seed).
struct RandomNegativeMiner {
  ms::Rng rng{7};
  ms::Triplets mine(const ms::Tensor<float>& d, const ms::BatchMasks& m) {
    ms::Triplets t;
    for (ms::index_t a = 0; a < d.dim(0); ++a) {
      std::vector<ms::index_t> neg;
      ms::index_t p = -1;
      for (ms::index_t j = 0; j < d.dim(0); ++j) {
        if (m.positives(a, j) && (p < 0 || d.at(a, j) > d.at(a, p))) p = j;
        if (m.negatives(a, j)) neg.push_back(j);
      }
      if (p < 0 || neg.empty()) continue;
      t.anchors.push_back(a);
      t.positives.push_back(p);
      t.negatives.push_back(neg[rng.below(neg.size())]);
    }
    return t;
  }
};
static_assert(ms::Miner<RandomNegativeMiner>);
// [/doc]

// [doc:loss] mean over all triplets of max(0, d(a,p) - d(a,n) + margin), built from ops
// (so its gradient comes from the tape: no hand-written backward).
struct PlainTripletLoss {
  float margin = 0.2f;
  ms::LossResult<float> operator()(const ms::Var<float>& x, const ms::Triplets& t) const {
    if (t.size() == 0) return {ms::ops::scale(ms::ops::sum_all(x), 0.0f), {}};  // zero loss, zero gradient
    ms::EuclideanDistance dist;
    auto& ctx = x.context();
    const auto ap = dist.pairs(x, t.anchors, t.positives), an = dist.pairs(x, t.anchors, t.negatives);
    const auto m = ctx.input(ms::Tensor<float>::full(ap.shape(), margin));
    const auto l = ms::ops::relu(ms::ops::add(ms::ops::sub(ap, an), m));
    ms::LossResult<float> r{ms::ops::mean_all(l), {}};
    r.stats.loss = r.loss.value()[0];
    r.stats.num_triplets = static_cast<ms::index_t>(t.size());
    for (ms::index_t k = 0; k < l.value().numel(); ++k) r.stats.num_non_zero += l.value()[k] > 0;
    r.stats.non_zero_rate = t.size() ? double(r.stats.num_non_zero) / double(t.size()) : 1.0;
    return r;
  }
};
static_assert(ms::TripletLoss<PlainTripletLoss>);
// [/doc]

// [doc:batch_size] double the batch while fewer than half the triplets are active, up to 64.
struct DoublingBatchSize {
  ms::index_t initial() const { return 8; }
  ms::index_t next(ms::index_t bs, double rate) const { return rate < 0.5 ? std::min<ms::index_t>(2 * bs, 64) : bs; }
};
static_assert(ms::BatchSizePolicy<DoublingBatchSize>);
// [/doc]

// [doc:optimizer] plain gradient descent over the model's trainable parameters.
struct PlainSGD {
  std::vector<ms::optim::NamedParam<float>> params;
  double rate;
  template <class Model>
  PlainSGD(Model& model, double lr) : params(ms::optim::trainable_parameters<float>(model)), rate(lr) {}
  void step() {
    for (auto& p : params)
      if (p.param->grad.defined()) p.param->value.array() -= float(rate) * p.param->grad.array();
  }
  void zero_grad() {
    for (auto& p : params) p.param->zero_grad();
  }
  void set_lr(double lr) { rate = lr; }
  double lr() const { return rate; }
};
static_assert(ms::Optimizer<PlainSGD>);
// [/doc]

// [doc:distance] L1 distances between descriptors (what the miner ranks by).
struct ManhattanDistance {
  template <class T>
  ms::Tensor<T> matrix(const ms::Tensor<T>& x) const {
    ms::Tensor<T> d({x.dim(0), x.dim(0)});
    for (ms::index_t i = 0; i < x.dim(0); ++i)
      for (ms::index_t j = 0; j < x.dim(0); ++j) {
        T s = 0;
        for (ms::index_t k = 0; k < x.dim(1); ++k) s += std::abs(x.at(i, k) - x.at(j, k));
        d.at(i, j) = s;
      }
    return d;
  }
};
static_assert(ms::HasDistanceMatrix<ManhattanDistance>);
// [/doc]

// [doc:masks] tighter radii than the reference: positives within 8 m, negatives beyond 30 m.
struct TightMasks {
  ms::BatchMasks operator()(const std::vector<ms::Position>& p) const {
    return ms::make_masks(p, {.positive_distance = 8.0, .negative_distance = 30.0});
  }
};
static_assert(ms::PlaceMasks<TightMasks>);
// [/doc]

// [doc:sampler] random anchors, each with one random positive, batch after batch.
struct RandomPairSampler {
  ms::SampledEpoch epoch(const ms::NeighbourIndex& index, const ms::SamplerRequest& r) const {
    ms::Rng rng(r.seed);
    ms::SampledEpoch e;
    const auto n = static_cast<ms::index_t>(index.size());
    const ms::index_t batches = r.max_batches > 0 ? r.max_batches : n / r.batch_size;
    for (ms::index_t b = 0; b < batches; ++b) {
      std::vector<ms::index_t> batch;
      while (static_cast<ms::index_t>(batch.size()) < r.batch_size) {
        const auto a = static_cast<ms::index_t>(rng.below(static_cast<std::uint64_t>(n)));
        const auto& pos = index.positives(a);
        if (pos.empty()) continue;
        batch.push_back(a);
        batch.push_back(pos[rng.below(pos.size())]);
      }
      e.batches.push_back(std::move(batch));
    }
    return e;
  }
};
static_assert(ms::Sampler<RandomPairSampler>);
// [/doc]

// [doc:schedule] cosine decay from the initial rate over `epochs` epochs.
struct CosineSchedule {
  int epochs = 20;
  double lr(int e, double base_lr) const { return base_lr * 0.5 * (1 + std::cos(std::numbers::pi * (e - 1) / epochs)); }
};
static_assert(ms::Schedule<CosineSchedule>);
// [/doc]

constexpr int kF = 16;
struct Toy {
  std::vector<ms::Position> pos;
  std::vector<ms::eval::Place> places;
  ms::Tensor<float> x;
};
Toy make_toy(int tracks, std::uint64_t seed) {
  ms::Rng code_rng(11), rng(seed);
  std::vector<float> code(60 * kF);
  for (auto& c : code) c = static_cast<float>(code_rng.normal());
  Toy t{{}, {}, ms::Tensor<float>::empty({60 * tracks, kF})};
  for (int k = 0, r = 0; k < tracks; ++k)
    for (int p = 0; p < 60; ++p, ++r) {
      t.pos.push_back({20.0 * p + rng.uniform(-2, 2), rng.uniform(-2, 2)});
      t.places.push_back({"t" + std::to_string(k), t.pos.back().northing, t.pos.back().easting, true});
      for (int f = 0; f < kF; ++f)
        t.x.at(r, f) = f < kF / 2 ? code[static_cast<std::size_t>(p * kF + f)] + static_cast<float>(0.3 * rng.normal())
                                  : static_cast<float>(3 * rng.normal());
    }
  return t;
}
}  // namespace

TEST_SUITE("train") {
  TEST_CASE("docs/policies.md: the four minimal custom policies train a model together") {
    const Toy train = make_toy(3, 2), test = make_toy(2, 3);
    ms::Rng init(3);
    ms::MLP<kF, 32, 8> model(init);
    PlainSGD sgd(model, 0.3);
    ms::Trainer trainer(model, sgd, DoublingBatchSize{}, RandomNegativeMiner{}, PlainTripletLoss{},
                        ms::TrainerOptions{.epochs = 20, .milestones = {16}, .progress = false});
    ms::TrainingHooks<ms::Tensor<float>> hooks;
    hooks.load = [&](const std::vector<ms::index_t>& rows, ms::Rng&) {
      ms::Tensor<float> b({static_cast<ms::index_t>(rows.size()), kF});
      for (std::size_t i = 0; i < rows.size(); ++i) std::copy_n(train.x.data() + rows[i] * kF, kF, b.data() + i * kF);
      return b;
    };
    hooks.forward = [&](ms::Context<float>& ctx, const ms::Tensor<float>& b) { return model.forward(ctx, ctx.input(b)); };
    hooks.validate = [&] {
      ms::Context<float> ctx(ms::Mode::eval);
      ms::NoGradGuard<float> ng(ctx);
      return ms::eval::evaluate(test.places, model.forward(ctx, ctx.input(test.x)).value().clone()).ar_at(1);
    };
    ms::Context<float> c0(ms::Mode::eval);
    const double before = ms::eval::evaluate(test.places, model.forward(c0, c0.input(test.x)).value().clone()).ar_at(1);
    trainer.fit(train.pos, hooks);
    const auto& h = trainer.history();
    REQUIRE(h.size() == 20);
    CHECK(h.front().batch_size == 8);
    const double after = h.back().val_ar_at_1;
    MESSAGE("custom policies: test AR@1 " << before << " -> " << after << " (chance 1/60), final batch " << h.back().batch_size);
    CHECK(after > 0.2);  // chance is 1/60
    CHECK(after > 2 * before);
    CHECK(h.back().lr == doctest::Approx(0.3 * 0.1));
  }

  TEST_CASE("docs/policies.md: all eight custom policies (distance, masks, sampler, schedule too) train a model") {
    const Toy train = make_toy(3, 2), test = make_toy(2, 3);
    ms::Rng init(3);
    ms::MLP<kF, 32, 8> model(init);
    PlainSGD sgd(model, 0.3);
    ms::Trainer trainer(model, sgd, DoublingBatchSize{}, RandomNegativeMiner{}, PlainTripletLoss{},
                        ms::TrainerOptions{.epochs = 20, .progress = false}, ManhattanDistance{}, TightMasks{},
                        RandomPairSampler{}, CosineSchedule{20});
    struct ToyTask {  // a TrainingTask with member functions instead of TrainingHooks' std::functions
      const Toy& train;
      const Toy& test;
      ms::MLP<kF, 32, 8>& model;
      ms::Tensor<float> load(const std::vector<ms::index_t>& rows, ms::Rng&) const {
        ms::Tensor<float> b({static_cast<ms::index_t>(rows.size()), kF});
        for (std::size_t i = 0; i < rows.size(); ++i) std::copy_n(train.x.data() + rows[i] * kF, kF, b.data() + i * kF);
        return b;
      }
      ms::Var<float> forward(ms::Context<float>& ctx, const ms::Tensor<float>& b) { return model.forward(ctx, ctx.input(b)); }
      double validate() {
        ms::Context<float> ctx(ms::Mode::eval);
        ms::NoGradGuard<float> ng(ctx);
        return ms::eval::evaluate(test.places, model.forward(ctx, ctx.input(test.x)).value().clone()).ar_at(1);
      }
    } task{train, test, model};
    const double before = task.validate();
    trainer.fit(train.pos, task);
    const auto& h = trainer.history();
    REQUIRE(h.size() == 20);
    MESSAGE("eight custom policies: test AR@1 " << before << " -> " << h.back().val_ar_at_1 << " (chance 1/60), final batch "
                                                << h.back().batch_size);
    CHECK(h.back().val_ar_at_1 > 0.1);  // chance is 1/60
    CHECK(h.back().val_ar_at_1 > 2 * before);
    CHECK(h.front().lr == doctest::Approx(0.3));
    CHECK(h.back().lr == doctest::Approx(0.3 * 0.5 * (1 + std::cos(std::numbers::pi * 19 / 20))));
    CHECK(h.front().batches == 60 * 3 / 8);  // RandomPairSampler: n / batch size batches
  }
}

#include <fstream>
#include <sstream>
#include <string>

TEST_SUITE("train") {
  TEST_CASE("docs/policies.md shows exactly the code compiled above") {
    auto slurp = [](const std::string& p) {
      std::ifstream f(p);
      REQUIRE_MESSAGE(f.good(), "cannot read " << p);
      std::stringstream ss;
      ss << f.rdbuf();
      return ss.str();
    };
    const std::string src = slurp(std::string(MSSPLACE_SOURCE_DIR) + "/tests/train/policies_doc.test.cpp");
    const std::string doc = slurp(std::string(MSSPLACE_SOURCE_DIR) + "/docs/policies.md");
    int blocks = 0;  // markers at the start of a line: "// [doc:NAME] ..." up to "// [/doc]"
    for (std::size_t at = src.find("\n// [doc:"); at != std::string::npos; at = src.find("\n// [doc:", at + 1)) {
      const std::size_t body = src.find('\n', at + 1) + 1, end = src.find("\n// [/doc]", body) + 1;
      REQUIRE(end > body);
      const std::string snippet = src.substr(body, end - body);
      CHECK_MESSAGE(doc.find(snippet) != std::string::npos,
                    "docs/policies.md lacks the snippet after '" << src.substr(at + 1, body - at - 2)
                                                                   << "': copy it from this file");
      ++blocks;
    }
    CHECK(blocks == 8);
  }
}
