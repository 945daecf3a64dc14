#include <doctest/doctest.h>

#include <atomic>
#include <mssplace/data/loader.hpp>

#include "support/testing.hpp"

using namespace mssplace;
using namespace mssplace::data;

namespace {
struct Item {
  index_t index;
  std::uint64_t draw;
};
std::vector<std::vector<Item>> drain(PrefetchLoader<Item>& l) {
  std::vector<std::vector<Item>> out;
  while (auto b = l.next()) out.push_back(std::move(*b));
  return out;
}
}  // namespace

TEST_SUITE("data") {
  TEST_CASE("loader: shuffled_batches is a seeded permutation") {
    auto b = shuffled_batches(10, 4, 7);
    REQUIRE(b.size() == 3);
    CHECK(b[2].size() == 2);
    std::vector<index_t> all;
    for (auto& x : b) all.insert(all.end(), x.begin(), x.end());
    std::sort(all.begin(), all.end());
    for (index_t i = 0; i < 10; ++i) CHECK(all[static_cast<std::size_t>(i)] == i);
    CHECK(shuffled_batches(10, 4, 7) == b);
    CHECK(shuffled_batches(10, 4, 8) != b);
    CHECK(shuffled_batches(10, 4, 7, true).size() == 2);
    CHECK(shuffled_batches(5, 2, 0, false, false)[1] == std::vector<index_t>{2, 3});
  }
  TEST_CASE("loader: same batches and per-sample draws for any number of workers") {
    auto batches = shuffled_batches(57, 5, 3);
    auto run = [&](int workers, int queue) {
      LoaderOptions o;
      o.workers = workers;
      o.queue = queue;
      o.seed = 11;
      PrefetchLoader<Item> l([](index_t i, Rng& rng) { return Item{i, rng.next_u64()}; }, batches, o);
      CHECK(l.num_batches() == 12);
      return drain(l);
    };
    const auto ref = run(0, 1);
    REQUIRE(ref.size() == 12);
    for (auto [w, q] : {std::pair{1, 1}, std::pair{2, 3}, std::pair{4, 2}}) {
      const auto got = run(w, q);
      REQUIRE(got.size() == ref.size());
      for (std::size_t b = 0; b < ref.size(); ++b) {
        REQUIRE(got[b].size() == ref[b].size());
        for (std::size_t j = 0; j < ref[b].size(); ++j) {
          CHECK(got[b][j].index == batches[b][j]);
          CHECK(got[b][j].draw == ref[b][j].draw);
        }
      }
    }
  }
  TEST_CASE("loader: the queue bounds how far the workers run ahead") {
    std::atomic<int> started{0};
    LoaderOptions o;
    o.workers = 3;
    o.queue = 2;
    PrefetchLoader<Item> l(
        [&](index_t i, Rng&) {
          ++started;
          return Item{i, 0};
        },
        shuffled_batches(40, 1, 0, false, false), o);
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    CHECK(started.load() <= 2);
    int consumed = 0;
    while (auto b = l.next()) {
      ++consumed;
      CHECK(started.load() <= consumed + 2);
    }
    CHECK(consumed == 40);
  }
  TEST_CASE("loader: bad samples fail the batch or are skipped and reported") {
    auto load = [](index_t i, Rng&) -> Item {
      if (i == 3 || i == 8) fail<IoError>("/data/", i, ".bin: broken");
      return Item{i, 0};
    };
    LoaderOptions o;
    o.workers = 2;
    o.on_bad = BadSamplePolicy::skip;
    {
      PrefetchLoader<Item> l(load, shuffled_batches(10, 4, 0, false, false), o);
      auto got = drain(l);
      REQUIRE(got.size() == 3);
      CHECK(got[0].size() == 3);
      CHECK(got[2].size() == 1);
      const auto bad = l.bad_samples();
      REQUIRE(bad.size() == 2);
      CHECK(bad[0].index == 3);
      CHECK(bad[1].problem == "/data/8.bin: broken");
    }
    o.on_bad = BadSamplePolicy::fail;
    PrefetchLoader<Item> l(load, shuffled_batches(10, 4, 0, false, false), o);
    CHECK_THROWS_WITH_AS(l.next(), "/data/3.bin: broken", IoError);  // batch 0 holds sample 3
    CHECK(l.next().has_value());                                        // the loader goes on with batch 1
    CHECK_THROWS_WITH_AS(l.next(), "/data/8.bin: broken", IoError);
    CHECK(!l.next().has_value());
  }
}
