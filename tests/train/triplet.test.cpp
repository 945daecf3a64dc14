// Distance, batch-hard miner and triplet margin loss against the PyTorch
// reimplementation of OPR's miner + pml's TripletMarginLoss (tools/golden/triplet.py).
#include <doctest/doctest.h>

#include <mssplace/autograd/gradcheck.hpp>
#include <mssplace/loss/triplet_margin.hpp>
#include <mssplace/mining/batch_hard.hpp>
#include <mssplace/mining/masks.hpp>

#include "support/testing.hpp"

using namespace mssplace;

namespace {
std::vector<Position> positions(const Tensor<double>& p) {
  std::vector<Position> out;
  for (index_t i = 0; i < p.dim(0); ++i) out.push_back({p.at(i, 0), p.at(i, 1)});
  return out;
}
}  // namespace

TEST_SUITE("train") {
  TEST_CASE("masks: positives 0 < d < 10 strict, negatives d > 50") {
    auto m = make_masks({{0, 0}, {0, 10}, {0, 9.999}, {0, 50}, {0, 50.001}, {0, 0}});
    CHECK_FALSE(m.positives(0, 0));
    CHECK_FALSE(m.positives(0, 5));  // exact duplicate is not a positive
    CHECK_FALSE(m.positives(0, 1));  // 10 m is not < 10
    CHECK(m.positives(0, 2));
    CHECK_FALSE(m.negatives(0, 3));  // 50 m is not > 50
    CHECK(m.negatives(0, 4));
  }

  TEST_CASE("miner and loss equal the PyTorch reference (generic, ties, dropped anchors, all-zero)") {
    auto g = testing::golden("triplet");
    for (const char* name : {"generic", "ties", "dropped", "zero"}) {
      CAPTURE(name);
      const std::string n = name;
      auto emb = g.get<double>(n + ".emb");
      auto masks = make_masks(positions(g.get<double>(n + ".pos")));
      Context<double> ctx(Mode::train);
      auto x = ctx.input(emb, true);
      BatchHardMiner miner;
      Triplets t = miner.mine(EuclideanDistance{}.matrix(emb), masks);
      CHECK(t.anchors == g.at(n + ".a").values<index_t>());
      CHECK(t.positives == g.at(n + ".p").values<index_t>());
      CHECK(t.negatives == g.at(n + ".n").values<index_t>());
      TripletMarginLoss loss;
      auto r = loss(x, t);
      CHECK(r.loss.item() == doctest::Approx(g.at(n + ".loss").values<double>()[0]).epsilon(1e-12));
      CHECK(r.stats.num_non_zero == g.at(n + ".non_zero").values<index_t>()[0]);
      CHECK(r.stats.num_triplets == static_cast<index_t>(t.size()));
      ctx.backward(r.loss);
      auto want = g.get<double>(n + ".grad");
      CHECK(testing::max_rel_diff(x.grad(), want, 1e-12) < 1e-9);
    }
  }

  TEST_CASE("float kernels: exact zeros, bitwise ties and symmetry, the same picks and values as double") {
    // Sizes off the 4-row blocks and 16-lane vectors, duplicated rows at every residue.
    const index_t b = 37, d = 35;
    Tensor<float> x = testing::random_tensor_f({b, d}, 5);
    for (index_t r = 5; r < b; r += 6)
      for (index_t e = 0; e < d; ++e) x[r * d + e] = x[e];
    const Tensor<float> m = EuclideanDistance{}.matrix(x);
    const Tensor<double> md = EuclideanDistance{}.matrix(x.cast<double>());
    for (index_t i = 0; i < b; ++i)
      for (index_t j = 0; j < b; ++j) {
        CAPTURE(i);
        CAPTURE(j);
        CHECK(m[i * b + j] == m[j * b + i]);
        if (i % 6 == 5) CHECK(m[i * b + j] == m[j]);  // row i repeats row 0
        CHECK(double(m[i * b + j]) == doctest::Approx(md[i * b + j]).epsilon(1e-5));
      }
    for (index_t i = 0; i < b; ++i) CHECK(m[i * b + i] == 0.0f);
    // the miner's float path picks what the double path picks on the same values
    std::vector<Position> pos;
    for (index_t i = 0; i < b; ++i) pos.push_back({20.0 * double(i / 3), 3.0 * double(i % 3)});
    const auto masks = make_masks(pos);
    BatchHardMiner mf, mdbl;
    const Triplets t = mf.mine(m, masks), td = mdbl.mine(m.cast<double>(), masks);
    CHECK(t.anchors == td.anchors);
    CHECK(t.positives == td.positives);
    CHECK(t.negatives == td.negatives);
    // pair distances equal the matrix bitwise; loss and gradient match double
    Context<float> cf(Mode::train);
    Context<double> cd(Mode::train);
    auto xf = cf.input(x, true);
    auto xd = cd.input(x.cast<double>(), true);
    TripletMarginLoss loss({.margin = 5.0});
    auto rf = loss(xf, t);
    auto rd = loss(xd, t);
    CHECK(rf.stats.num_non_zero == rd.stats.num_non_zero);
    CHECK(rf.loss.item() == doctest::Approx(rd.loss.item()).epsilon(1e-5));
    auto pf = EuclideanDistance{}.pairs(xf, t.anchors, t.negatives);
    auto pd = EuclideanDistance{}.pairs(xd, t.anchors, t.negatives);
    for (std::size_t q = 0; q < t.size(); ++q) {
      CHECK(pf.value()[static_cast<index_t>(q)] == m[t.anchors[q] * b + t.negatives[q]]);
      CHECK(pd.value()[static_cast<index_t>(q)] == md[t.anchors[q] * b + t.negatives[q]]);
    }
    cf.backward(rf.loss);
    cd.backward(rd.loss);
    CHECK(testing::max_rel_diff(xf.grad().cast<double>(), xd.grad(), 1e-6) < 1e-4);
  }

  TEST_CASE("no triplets: zero loss, zero gradient, rate 1") {
    Context<double> ctx(Mode::train);
    auto x = ctx.input(testing::random_tensor({4, 3}, 1), true);
    auto r = TripletMarginLoss{}(x, Triplets{});
    CHECK(r.loss.item() == 0.0);
    CHECK(r.stats.non_zero_rate == 1.0);
    ctx.backward(r.loss);
    CHECK(x.grad().array().abs().maxCoeff() == 0.0);
  }

  TEST_CASE("loss gradient by finite differences (swap on and off)") {
    Triplets t{{0, 1, 2, 3}, {1, 0, 3, 2}, {4, 5, 5, 4}};
    for (bool swap : {true, false}) {
      TripletMarginLoss loss({.margin = 1.5, .swap = swap});
      auto r = gradcheck(
          [&](Context<double>&, const std::vector<Var<double>>& v) { return loss(v[0], t).loss; },
          {testing::random_tensor({6, 5}, 11)});
      CHECK_MESSAGE(r.ok, r.report);
    }
    auto r = gradcheck(
        [&](Context<double>&, const std::vector<Var<double>>& v) {
          return EuclideanDistance{}.pairs(v[0], {0, 1, 2}, {3, 4, 0});
        },
        {testing::random_tensor({5, 4}, 12)});
    CHECK_MESSAGE(r.ok, r.report);
  }

  TEST_CASE("bad input") {
    Context<double> ctx;
    auto x = ctx.input(testing::random_tensor({3, 2}, 1));
    CHECK_THROWS_AS(EuclideanDistance{}.pairs(x, {0}, {3}), ShapeError);
    CHECK_THROWS_AS(make_masks({{0, 0}, {std::nan(""), 0}}), ValueError);
  }
}
