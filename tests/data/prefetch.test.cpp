#include <doctest/doctest.h>

#include <atomic>
#include <mssplace/data/prefetch.hpp>
#include <string>

using namespace mssplace;
using namespace mssplace::data;

TEST_SUITE("data") {
  TEST_CASE("prefetch: items come out in order for any number of workers, and never more than `queue` ahead") {
    for (auto [w, q] : {std::pair{0, 1}, std::pair{1, 1}, std::pair{1, 3}, std::pair{3, 2}}) {
      std::atomic<int> loaded{0};
      Prefetcher<std::string> p([&](std::size_t k) { ++loaded; return "item" + std::to_string(k); }, 9,
                                {.workers = w, .queue = q});
      CHECK(p.size() == 9);
      for (std::size_t k = 0; k < 9; ++k) {
        auto it = p.next();
        REQUIRE(it.has_value());
        CHECK(*it == "item" + std::to_string(k));
        CHECK(loaded.load() <= static_cast<int>(k) + 1 + q);  // consumed k + 1, at most q ahead
      }
      CHECK_FALSE(p.next().has_value());
    }
  }
  TEST_CASE("prefetch: a load's exception is rethrown for its item, and the next items still come") {
    for (int w : {0, 2}) {
      Prefetcher<int> p([](std::size_t k) -> int {
        if (k == 1) throw ValueError("bad item 1");
        return static_cast<int>(k);
      }, 3, {.workers = w, .queue = 2});
      CHECK(*p.next() == 0);
      CHECK_THROWS_WITH_AS(p.next(), doctest::Contains("bad item 1"), ValueError);
      CHECK(*p.next() == 2);
      CHECK_FALSE(p.next().has_value());
    }
    CHECK_THROWS_AS(Prefetcher<int>([](std::size_t) { return 0; }, 1, {.workers = 0, .queue = 0}), ValueError);
  }
}
