#include <doctest/doctest.h>

#include <chrono>
#include <mssplace/train/batch_sampler.hpp>
#include <mssplace/train/batch_size.hpp>
#include <set>

using namespace mssplace;

namespace {
// A route: places every 4 m along a line, driven `tracks` times with jitter.
std::vector<Position> route(int places, int tracks, std::uint64_t seed) {
  Rng rng(seed);
  std::vector<Position> p;
  for (int t = 0; t < tracks; ++t)
    for (int i = 0; i < places; ++i) p.push_back({4.0 * i + rng.uniform(-1, 1), rng.uniform(-1, 1)});
  return p;
}
}  // namespace

TEST_SUITE("train") {
  TEST_CASE("dynamic batch size sequence 16 -> 22 -> 30 -> 42 -> 58 -> 80 -> 112 -> 128") {
    DynamicBatchSize p;
    std::vector<index_t> seq{p.initial()};
    for (int i = 0; i < 9; ++i) seq.push_back(p.next(seq.back(), 0.5));
    CHECK(seq == std::vector<index_t>{16, 22, 30, 42, 58, 80, 112, 128, 128, 128});
    CHECK(p.next(16, 0.7) == 16);  // not below the threshold
    CHECK(p.next(16, 0.69) == 22);
    DynamicBatchSize small({.initial = 4, .limit = 128});
    CHECK(small.next(4, 0.0) == 6);  // int(5.6)=5 -> 4 (even) == bs -> +2
    CHECK(FixedBatchSize{8}.next(8, 0.0) == 8);
  }

  TEST_CASE("neighbour index: strict radii, sorted, self excluded from positives") {
    NeighbourIndex idx({{0, 0}, {0, 9.99}, {0, 10}, {0, 49.9}, {0, 50}, {0, 0}});
    CHECK(idx.positives(0) == std::vector<index_t>{1});
    CHECK(idx.non_negatives(0) == std::vector<index_t>{0, 1, 2, 3, 5});
  }

  TEST_CASE("neighbour index scales: 100,000 places in seconds") {
    auto pos = route(20000, 5, 3);
    auto t0 = std::chrono::steady_clock::now();
    NeighbourIndex idx(pos);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    MESSAGE("NeighbourIndex over " << pos.size() << " places: " << s << " s");
    CHECK(s < 20.0);
    // brute-force check of a few rows
    for (index_t i : {0, 777, 54321, 99999}) {
      std::vector<index_t> want;
      for (index_t j = 0; j < static_cast<index_t>(pos.size()); ++j) {
        const double d = geo_distance(pos[static_cast<std::size_t>(i)], pos[static_cast<std::size_t>(j)]);
        if (d > 0 && d < 10) want.push_back(j);
      }
      CHECK(idx.positives(i) == want);
    }
  }

  TEST_CASE("sampler: batches of positive pairs, seeded, drop_last, regenerated each epoch") {
    auto pos = route(200, 3, 5);
    NeighbourIndex idx(pos);
    BatchSampler s1(idx, {.batch_size = 16, .seed = 42}), s2(idx, {.batch_size = 16, .seed = 42});
    auto e1 = s1.epoch(), e2 = s2.epoch();
    CHECK(e1 == e2);  // seeded determinism
    CHECK(e1.size() > 10);
    std::set<index_t> anchors;
    for (const auto& b : e1) {
      CHECK(b.size() == 16);  // drop_last: all full
      for (std::size_t k = 0; k < b.size(); k += 2) {
        const double d = geo_distance(pos[static_cast<std::size_t>(b[k])], pos[static_cast<std::size_t>(b[k + 1])]);
        CHECK(d > 0);
        CHECK(d < 10);
        CHECK(anchors.insert(b[k]).second);  // an anchor is used once per epoch
      }
    }
    auto e1b = s1.epoch();
    CHECK(e1b != e1);  // a new shuffle next epoch
    s1.set_batch_size(22);
    for (const auto& b : s1.epoch()) CHECK(b.size() == 22);
    CHECK_THROWS_AS(BatchSampler(idx, {.batch_size = 3}), ValueError);
  }

  TEST_CASE("bad data: a batch with no valid triplet is skipped and counted, never trained on") {
    // Two clusters 1 km apart, each 8 places within 2 m: any batch mixes them (a triplet
    // exists) or not; with everything in one cluster no batch has a negative.
    std::vector<Position> one;
    for (int i = 0; i < 8; ++i) one.push_back({0.25 * i, 0});
    NeighbourIndex idx(one);
    BatchSampler s(idx, {.batch_size = 4, .seed = 5});
    CHECK(s.epoch().empty());
    CHECK(s.skipped_batches() == 2);
    auto two = one;
    for (int i = 0; i < 8; ++i) two.push_back({1000 + 0.25 * i, 0});
    NeighbourIndex idx2(two);
    BatchSampler s2(idx2, {.batch_size = 16, .seed = 5});
    const auto b = s2.epoch();
    REQUIRE(b.size() == 1);
    CHECK(s2.skipped_batches() == 0);
  }
}
