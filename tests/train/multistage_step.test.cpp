// The multi-stage step (train/multistage_step.hpp) against the single-pass
// step, in double: three Adam steps of the Trainer, then every gradient and
// parameter compared.
//  - A model without batch norm or dropout: any chunk size gives the
//    single-pass result (up to summation order), since every sample's
//    descriptor depends on that sample only.
//  - A model WITH batch norm and dropout: per-chunk statistics differ from
//    whole-batch statistics by design (MinkLoc3Dv2's semantics), so the
//    equivalence that holds is the multi-stage step with one chunk = the
//    batch against the single pass (same seed, same statistics), and chunked
//    runs are checked to be self-consistent (stage 3 reproduces stage 1).
#include <doctest/doctest.h>

#include <mssplace/layers/batch_norm.hpp>
#include <mssplace/layers/dropout.hpp>
#include <mssplace/layers/linear.hpp>
#include <mssplace/ops/activation.hpp>
#include <mssplace/optim/adam.hpp>
#include <mssplace/train/trainer.hpp>

using namespace mssplace;

namespace {
constexpr int kFeat = 12, kHidden = 24, kOut = 6;

template <bool WithBn>
struct Net {
  Linear<kFeat, kHidden, double> fc1;
  BatchNorm1d<kHidden, double> bn;
  Dropout<double> drop;
  Linear<kHidden, kOut, double> fc2;
  explicit Net(Rng& r) : fc1(r), bn(r), drop(r, {.p = 0.2}), fc2(r) {}
  Var<double> forward(Context<double>& ctx, const Var<double>& x) {
    Var<double> h = fc1.forward(ctx, x);
    if constexpr (WithBn) h = drop.forward(ctx, bn.forward(ctx, h));
    return fc2.forward(ctx, ops::relu(h));
  }
  template <class V>
  void visit_parameters(V& v) {
    visit_child(v, "fc1", fc1);
    if constexpr (WithBn) visit_child(v, "bn", bn);
    visit_child(v, "fc2", fc2);
  }
};

struct Batch {
  Tensor<double> x;
};

// 30 places on a line, 4 noisy views each.
struct World {
  std::vector<Position> pos;
  Tensor<double> x;
};
World world() {
  World w;
  Rng rng(7);
  w.x = Tensor<double>::empty({120, kFeat});
  for (index_t r = 0; r < 120; ++r) {
    const index_t place = r % 30;
    w.pos.push_back({20.0 * static_cast<double>(place) + rng.uniform(-2, 2), rng.uniform(-2, 2)});
    for (int f = 0; f < kFeat; ++f) w.x.at(r, f) = std::sin(0.7 * double(place) * (f + 1)) + 0.3 * rng.normal();
  }
  return w;
}

Tensor<double> data_slice(const Tensor<double>& x, index_t s, index_t e) {
  Tensor<double> out = Tensor<double>::empty({e - s, x.dim(1)});
  std::copy_n(x.data() + s * x.dim(1), (e - s) * x.dim(1), out.data());
  return out;
}

template <class M>
TrainingHooks<Batch, double> hooks(M& model, const World& w, bool with_slice = true) {
  TrainingHooks<Batch, double> h;
  h.load = [&w](const std::vector<index_t>& rows, Rng& rng) {
    Batch b{Tensor<double>::empty({static_cast<index_t>(rows.size()), kFeat})};
    for (std::size_t i = 0; i < rows.size(); ++i)
      for (int f = 0; f < kFeat; ++f) b.x.at(static_cast<index_t>(i), f) = w.x.at(rows[i], f) + 0.01 * rng.normal();
    return b;
  };
  h.forward = [&model](Context<double>& ctx, const Batch& b) { return model.forward(ctx, ctx.input(b.x)); };
  if (with_slice)
    h.slice = [](const Batch& b, index_t s, index_t e) { return Batch{data_slice(b.x, s, e)}; };
  return h;
}

struct Result {
  std::vector<double> values, grads;
  double loss = 0;
};

// Three Adam steps (one epoch of 3 batches of 16) with the given chunk size.
template <bool WithBn>
Result train(index_t chunk) {
  const World w = world();
  Rng init(11);
  Net<WithBn> model(init);
  optim::Adam<double> adam(model, {.lr = 1e-2});
  Trainer trainer(model, adam, FixedBatchSize{16}, BatchHardMiner{}, TripletMarginLoss<>{},
                  TrainerOptions{.epochs = 1, .progress = false, .max_batches_per_epoch = 3, .chunk = chunk});
  trainer.fit(w.pos, hooks(model, w));
  Result r;
  for (auto& [n, p] : named_parameters<double>(model)) {
    (void)n;
    for (index_t i = 0; i < p->value.numel(); ++i) r.values.push_back(p->value[i]);
    if (p->grad.defined())
      for (index_t i = 0; i < p->grad.numel(); ++i) r.grads.push_back(p->grad[i]);
  }
  r.loss = trainer.history().back().loss;
  return r;
}

double rel_diff(const std::vector<double>& a, const std::vector<double>& b) {
  REQUIRE(a.size() == b.size());
  double d = 0, n = 0;
  for (std::size_t i = 0; i < a.size(); ++i) d += (a[i] - b[i]) * (a[i] - b[i]), n += a[i] * a[i];
  return std::sqrt(d / std::max(n, 1e-300));
}
}  // namespace

TEST_SUITE("train") {
  TEST_CASE("multi-stage step: without batch norm, chunks of 4, 5 and 15 give the single-pass gradients and parameters") {
    const Result single = train<false>(0);
    REQUIRE(single.grads.size() > 0);
    for (index_t chunk : {4, 5, 15}) {
      const Result chunked = train<false>(chunk);
      INFO("chunk " << chunk);
      // summation order only (measured 2e-12 .. 7e-11); Adam's 1/sqrt(v) enlarges it on near-zero gradients
      CHECK(rel_diff(single.grads, chunked.grads) < 1e-10);
      CHECK(rel_diff(single.values, chunked.values) < 1e-9);
      CHECK(chunked.loss == doctest::Approx(single.loss).epsilon(1e-12));
    }
  }

  TEST_CASE("multi-stage step: with batch norm and dropout, one chunk = the batch equals the single pass") {
    const World w = world();
    auto run = [&](bool multistage) {
      Rng init(11);
      Net<true> model(init);
      auto h = hooks(model, w);
      std::vector<index_t> rows;
      for (index_t i = 0; i < 16; ++i) rows.push_back(i % 2 ? i + 29 : i);  // pairs 30 apart: the same place
      std::vector<Position> bp;
      for (index_t r : rows) bp.push_back(w.pos[static_cast<std::size_t>(r)]);
      Rng rng(5);
      const Batch b = h.load(rows, rng);
      BatchHardMiner miner;
      StepStats s;
      if (multistage) {
        s = multistage_step<double>(model, b, bp, h.forward, h.slice, miner, TripletMarginLoss<>{}, 99, StepPlan{});
      } else {
        for (auto& [n, p] : named_parameters<double>(model)) p->zero_grad();
        Context<double> ctx(Mode::train, 99);
        auto e = h.forward(ctx, b);
        Triplets t;
        {
          NoGradGuard<double> ng(ctx);
          t = miner.mine(EuclideanDistance{}.matrix(e.value()), make_masks(bp));
        }
        auto res = TripletMarginLoss<>{}(e, t);
        ctx.backward(res.loss);
        s.loss = res.stats.loss;
      }
      std::vector<double> g, buf;
      for (auto& [n, p] : named_parameters<double>(model)) {
        if (p->grad.defined()) g.insert(g.end(), p->grad.data(), p->grad.data() + p->grad.numel());
        else buf.insert(buf.end(), p->value.data(), p->value.data() + p->value.numel());
      }
      return std::make_tuple(g, buf, s.loss);
    };
    const auto [g1, b1, l1] = run(false);
    const auto [g2, b2, l2] = run(true);
    CHECK(l1 > 0);
    CHECK(l1 == doctest::Approx(l2).epsilon(1e-13));
    CHECK(rel_diff(g1, g2) < 1e-12);
    CHECK(rel_diff(b1, b2) < 1e-13);  // running statistics updated once (stage 1's update undone)
  }

  TEST_CASE("multi-stage step: with batch norm and dropout, chunked steps are self-consistent and differ from one pass") {
    const Result single = train<true>(0);
    const Result chunked = train<true>(8);  // stage 3 must reproduce stage 1 per chunk, or the step throws
    CHECK(std::isfinite(chunked.loss));
    CHECK(rel_diff(single.values, chunked.values) > 1e-6);  // per-chunk statistics: a documented difference
  }

  TEST_CASE("multi-stage step: a forward that is not reproducible, or hooks without slice, are clear errors") {
    const World w = world();
    Rng init(11);
    Net<false> model(init);
    auto h = hooks(model, w);
    Rng outside(1);  // a random draw outside ctx.rng(): stage 3 sees other values than stage 1
    h.forward = [&](Context<double>& ctx, const Batch& b) {
      Tensor<double> x = b.x.clone();
      for (index_t i = 0; i < x.numel(); ++i) x[i] += outside.normal();
      return model.forward(ctx, ctx.input(x));
    };
    optim::Adam<double> adam(model);
    Trainer trainer(model, adam, FixedBatchSize{16}, BatchHardMiner{}, TripletMarginLoss<>{},
                    TrainerOptions{.epochs = 1, .progress = false, .max_batches_per_epoch = 1, .chunk = 8});
    CHECK_THROWS_WITH_AS(trainer.fit(w.pos, h), doctest::Contains("reproducible"), Error);
    auto h2 = hooks(model, w, false);
    CHECK_THROWS_WITH_AS(trainer.fit(w.pos, h2), doctest::Contains("slice"), ValueError);
  }

  TEST_CASE("rank_slice: slices cover the batch in order and differ in size by at most one") {
    for (index_t n : {4, 7, 16, 17}) {
      for (int size : {1, 2, 3, 4}) {
        index_t next = 0;
        for (int r = 0; r < size; ++r) {
          const Slice s = rank_slice(n, size, r);
          CHECK(s.begin == next);
          CHECK(s.size() >= n / size);
          CHECK(s.size() <= n / size + 1);
          next = s.end;
        }
        CHECK(next == n);
      }
    }
  }
}
