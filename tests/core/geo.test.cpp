#include <doctest/doctest.h>

#include <mssplace/core/geo.hpp>
#include <mssplace/eval/recall.hpp>
#include <mssplace/mining/masks.hpp>

using namespace mssplace;

TEST_SUITE("core") {
  TEST_CASE("geo_distance: one metric for mining positions and evaluation places") {
    const Position a{0, 0}, b{3, 4};
    CHECK(geo_distance(a, b) == 5.0);
    const eval::Place q{"t1", 10, 20, true}, d{"t2", 13, 24, false};
    CHECK(eval::geo_distance(q, d) == 5.0);
    CHECK(geo_distance(Position{10, 20}, d) == 5.0);  // mixed types
    // Large UTM-like coordinates keep metre precision (double, hypot).
    const Position u{5735000.25, 620000.5}, v{5735025.25, 620000.5};
    CHECK(geo_distance(u, v) == 25.0);
    static_assert(GeoPosition<Position> && GeoPosition<eval::Place>);
    static_assert(!GeoPosition<int>);
  }
}
