#include <doctest/doctest.h>

#include <cmath>
#include <cstdio>
#include <mssplace/eval/pointnetvlad.hpp>
#include <mssplace/eval/recall.hpp>

#include "support/testing.hpp"

using namespace mssplace;
using namespace mssplace::eval;

namespace {
Tensor<float> col(const std::vector<float>& v) { return Tensor<float>::from({static_cast<index_t>(v.size()), 1}, v); }

// The hand-computed two-track case (positions on the northing axis, 1-D descriptors):
//  A: a0 n=0 (d 0), a1 n=100 (d 10), a2 n=500 (d 0.6)  all queries
//  B: b0 n=25 (d 0.5, query), b1 n=125.001 (d 0.2), b2 n=90 (d 0.4)
// A->B: a0 ranks b1 b2 b0, true match b0 only (exactly 25 m: inclusive) -> first match rank 3;
//       a1 ranks b0 b2 b1, true match b2 only (b1 is 25.001 m away)   -> first match rank 2;
//       a2 has no database row within 25 m: not in Q*.   R@1 = 0, R@2 = 1/2, R@3.. = 1.
// B->A: b0 ranks a2 a0 a1, true match a0 -> rank 2.        R@1 = 0, R@2.. = 1.
// |D| = 3 -> T = 1, K = 3 (all rows). AR@1 = 0, AR@2 = 0.75, AR@3..25 = 1, AR@1% = 0.
// Top-1 errors: A->B (125.001 + 75) / 2, B->A 475.
std::vector<Place> two_tracks() {
  return {{"A", 0, 0, true},     {"A", 100, 0, true},      {"A", 500, 0, true},
          {"B", 25, 0, true},    {"B", 125.001, 0, false}, {"B", 90, 0, false}};
}
std::vector<float> two_track_desc() { return {0, 10, 0.6f, 0.5f, 0.2f, 0.4f}; }
}  // namespace

TEST_SUITE("eval") {
  TEST_CASE("1% threshold: Python round (half to even), at least 1") {
    const std::vector<std::pair<index_t, index_t>> cases{{1, 1},    {49, 1},   {50, 1},   {51, 1},   {149, 1},
                                                         {150, 2},  {151, 2},  {249, 2},  {250, 2},  {251, 3},
                                                         {350, 4},  {449, 4},  {450, 4},  {2450, 24}, {2550, 26},
                                                         {445, 4},  {9492, 95}};
    for (auto [n, t] : cases) {
      CAPTURE(n);
      CHECK(one_percent_threshold(n) == t);
    }
  }

  TEST_CASE("hand-computed two-track case: 25 m inclusive, fewer than 25 rows, top-1 error") {
    auto r = evaluate(two_tracks(), col(two_track_desc()));
    REQUIRE(r.tracks == std::vector<std::string>{"A", "B"});
    REQUIRE(r.pairs.size() == 2);
    CHECK(r.num_pairs == 2);
    CHECK(r.num_skipped == 0);
    const auto& ab = r.pairs[0];
    CHECK(ab.query_track == 0);
    CHECK(ab.db_track == 1);
    CHECK(ab.num_queries == 3);
    CHECK(ab.num_matchable == 2);
    CHECK(ab.threshold == 1);
    CHECK(ab.k == 3);
    CHECK(ab.retrieved == std::vector<index_t>{4, 5, 3, 3, 5, 4, 3, 5, 4});
    CHECK(ab.first_match == std::vector<int>{2, 1, -1});
    CHECK(ab.matchable == std::vector<unsigned char>{1, 1, 0});
    CHECK(ab.recall_at_n[0] == 0.0);
    CHECK(ab.recall_at_n[1] == 0.5);
    for (int n = 3; n <= 25; ++n) CHECK(ab.recall_at_n[static_cast<std::size_t>(n - 1)] == 1.0);
    CHECK(ab.mean_top1_error == doctest::Approx((125.001 + 75.0) / 2));
    const auto& ba = r.pairs[1];
    CHECK(ba.num_queries == 1);
    CHECK(ba.retrieved == std::vector<index_t>{2, 0, 1});
    CHECK(ba.recall_at_n[0] == 0.0);
    CHECK(ba.recall_at_n[1] == 1.0);
    CHECK(r.ar_at(1) == 0.0);
    CHECK(r.ar_at(2) == 0.75);
    CHECK(r.ar_at(3) == 1.0);
    CHECK(r.ar_at(25) == 1.0);
    CHECK(r.ar_at_1_percent == 0.0);
    CHECK(r.mean_top1_error == doctest::Approx(((125.001 + 75.0) / 2 + 475.0) / 2));
  }

  TEST_CASE("pairs without a matchable query are skipped, not counted as zero") {
    auto places = two_tracks();
    auto desc = two_track_desc();
    // Track C: far away (no true match either way), with queries.
    places.push_back({"C", 10000, 0, true});
    places.push_back({"C", 10010, 0, true});
    desc.push_back(0.05f);
    desc.push_back(9.9f);
    // Track D: no queries at all; its rows only serve as a database.
    places.push_back({"D", 15, 5, false});
    desc.push_back(100.f);
    auto r = evaluate(places, col(desc));
    CHECK(r.pairs.size() == 12);
    // A->D and B->D are real pairs (a0 and b0 are within 25 m of D's only row: rank 1 always matches).
    CHECK(r.num_pairs == 4);
    CHECK(r.num_skipped == 8);
    CHECK(r.ar_at(1) == doctest::Approx((0.0 + 0.0 + 1.0 + 1.0) / 4));
    CHECK(r.ar_at(2) == doctest::Approx((0.5 + 1.0 + 1.0 + 1.0) / 4));
    // Same averages as before on the pairs A->B and B->A:
    CHECK(r.pairs[0].recall_at_n == evaluate(two_tracks(), col(two_track_desc())).pairs[0].recall_at_n);
  }

  TEST_CASE("descriptor ties: the lower database index is retrieved first") {
    // Query q at 0; database rows r0 (far, non-match) and r1 (match) with the same descriptor.
    std::vector<Place> p{{"A", 0, 0, true}, {"B", 1000, 0, false}, {"B", 5, 0, false}};
    auto r = evaluate(p, col({1, 2, 2}));
    CHECK(r.pairs[0].recall_at_n[0] == 0.0);  // r0 wins the tie
    CHECK(r.pairs[0].recall_at_n[1] == 1.0);
    std::vector<Place> p2{{"A", 0, 0, true}, {"B", 5, 0, false}, {"B", 1000, 0, false}};
    CHECK(evaluate(p2, col({1, 2, 2})).pairs[0].recall_at_n[0] == 1.0);
  }

  TEST_CASE("banker's rounding decides Recall@1%: 250 rows -> T = 2, 251 rows -> T = 3") {
    for (index_t size : {250, 251}) {
      std::vector<Place> p{{"A", 0, 0, true}};
      std::vector<float> d{0};
      // Rows 0, 1: nearest descriptors, far away. Row 2: the true match, third by descriptor.
      p.push_back({"B", 900, 0, false});
      d.push_back(1);
      p.push_back({"B", 901, 0, false});
      d.push_back(2);
      p.push_back({"B", 3, 0, false});
      d.push_back(3);
      for (index_t i = 3; i < size; ++i) {
        p.push_back({"B", 2000.0 + static_cast<double>(i), 0, false});
        d.push_back(100.f + static_cast<float>(i));
      }
      auto r = evaluate(p, col(d));
      REQUIRE(r.num_pairs == 1);
      CAPTURE(size);
      CHECK(r.pairs[0].threshold == (size == 250 ? 2 : 3));
      CHECK(r.ar_at_1_percent == (size == 250 ? 0.0 : 1.0));
      CHECK(r.ar_at(3) == 1.0);
    }
  }

  TEST_CASE("bad input: clear errors, single track documented") {
    auto places = two_tracks();
    CHECK_THROWS_AS(evaluate(places, col({1, 2, 3})), ShapeError);  // rows do not match the table
    auto d = two_track_desc();
    d[3] = std::nanf("");
    try {
      evaluate(places, col(d));
      FAIL("NaN accepted");
    } catch (const ValueError& e) {
      CHECK(std::string(e.what()).find("row 3") != std::string::npos);
    }
    std::vector<Place> one{{"A", 0, 0, true}, {"A", 1, 0, true}};
    auto r = evaluate(one, col({0, 1}));
    CHECK(r.num_pairs == 0);
    CHECK(r.pairs.empty());
    CHECK(std::isnan(r.ar_at(1)));
    CHECK(std::isnan(r.ar_at_1_percent));
    auto none = evaluate({}, Tensor<float>({0, 4}));
    CHECK(none.num_pairs == 0);
  }

  TEST_CASE("model path: descriptors computed by a callback in batches") {
    auto desc = two_track_desc();
    std::vector<std::pair<index_t, index_t>> calls;
    DescriptorFn fn = [&](index_t b, index_t e) {
      calls.emplace_back(b, e);
      return col(std::vector<float>(desc.begin() + b, desc.begin() + e));
    };
    auto r = evaluate_model(two_tracks(), fn, {}, 4);
    CHECK(calls == std::vector<std::pair<index_t, index_t>>{{0, 4}, {4, 6}});
    CHECK(r.ar_at(2) == 0.75);
    DescriptorFn bad = [](index_t b, index_t e) { return Tensor<float>({e - b + 1, 2}); };
    CHECK_THROWS_AS(evaluate_model(two_tracks(), bad), ShapeError);
  }

  TEST_CASE("golden: numpy ModelTester reference on random toy data (1,051 rows, 5 tracks)") {
    auto g = testing::golden("recall_ref");
    const auto north = g.at("toy_northing").values<double>(), east = g.at("toy_easting").values<double>();
    const auto track = g.at("toy_track").values<std::int64_t>();
    const auto inq = g.at("toy_in_query").values<int>();
    std::vector<Place> p;
    for (std::size_t i = 0; i < north.size(); ++i)
      p.push_back({"t" + std::to_string(track[i]), north[i], east[i], inq[i] != 0});
    auto r = evaluate(p, g.get<float>("toy_descriptors"));
    const auto ar = g.at("toy_ar_at_n").values<double>();
    const auto r1 = g.at("toy_pair_recall_at_1").values<double>();
    const auto r1p = g.at("toy_pair_recall_at_1_percent").values<double>();
    CHECK(r.num_pairs == g.at("toy_num_pairs").values<std::int64_t>()[0]);
    for (int n = 1; n <= 25; ++n) CHECK(r.ar_at(n) == doctest::Approx(ar[static_cast<std::size_t>(n - 1)]).epsilon(1e-12));
    CHECK(r.ar_at_1_percent == doctest::Approx(g.at("toy_ar_at_1_percent").values<double>()[0]).epsilon(1e-12));
    REQUIRE(r.pairs.size() == r1.size());
    for (std::size_t k = 0; k < r1.size(); ++k) {
      CAPTURE(k);
      CHECK(r.pairs[k].empty == std::isnan(r1[k]));
      if (!r.pairs[k].empty) {
        CHECK(r.pairs[k].recall_at_n[0] == doctest::Approx(r1[k]).epsilon(1e-12));
        CHECK(r.pairs[k].recall_at_1_percent == doctest::Approx(r1p[k]).epsilon(1e-12));
      }
    }
  }

  TEST_CASE("real Oxford locations (23 runs, 506 pairs): noisy-position descriptors vs sklearn KDTree reference") {
    auto g = testing::golden("recall_ref");
    if (!g.contains("oxford_descriptors")) {
      MESSAGE("skipped: recall_ref.safetensors was generated without ../shared/data");
      return;
    }
    const auto north = g.at("oxford_northing").values<double>(), east = g.at("oxford_easting").values<double>();
    const auto track = g.at("oxford_track").values<std::int64_t>();
    const auto inq = g.at("oxford_in_query").values<int>();
    std::vector<Place> p;
    char name[16];
    index_t box_agree = 0;
    for (std::size_t i = 0; i < north.size(); ++i) {
      std::snprintf(name, sizeof name, "t%02d", static_cast<int>(track[i]));
      p.push_back({name, north[i], east[i], inq[i] != 0});
      box_agree += pointnetvlad_in_test_region(north[i], east[i]) == (inq[i] != 0);
    }
    CHECK(box_agree == static_cast<index_t>(north.size()));  // the C++ region boxes pick the same 3,030 queries
    auto r = evaluate(p, g.get<float>("oxford_descriptors"));
    CHECK(r.num_pairs == 506);
    const auto ar = g.at("oxford_ar_at_n").values<double>();
    for (int n = 1; n <= 25; ++n) CHECK(r.ar_at(n) == doctest::Approx(ar[static_cast<std::size_t>(n - 1)]).epsilon(1e-12));
    CHECK(r.ar_at_1_percent == doctest::Approx(g.at("oxford_ar_at_1_percent").values<double>()[0]).epsilon(1e-12));
    const auto r1 = g.at("oxford_pair_recall_at_1").values<double>();
    index_t same = 0;
    for (std::size_t k = 0; k < r1.size(); ++k) same += r.pairs[k].recall_at_n[0] == doctest::Approx(r1[k]).epsilon(1e-12);
    CHECK(same == 506);
    MESSAGE("Oxford noisy positions: AR@1 " << r.ar_at(1) << ", AR@1% " << r.ar_at_1_percent);
  }

  TEST_CASE("real Oxford locations: descriptor = position gives AR@N = 1 (exact argument)") {
    // The nearest database row by descriptor is the nearest by position; a query in Q* has a row
    // within 25 m, so its top-1 is within 25 m: Recall@1 = 1 for every pair (ties do not matter:
    // a tied row is as close). Float rounding of the GEMM expansion can only flip near-equal pairs
    // straddling exactly 25 m, so allow one query in ten thousand.
    const std::string base = testing::shared_data("pointnetvlad_oxford_eval_csv");
    if (base.empty()) {
      MESSAGE("skipped: ../shared/data/pointnetvlad_oxford_eval_csv is absent");
      return;
    }
    auto split = make_pointnetvlad_split(base + "/benchmark_datasets");
    CHECK(split.eval_runs_found.size() == 23);
    CHECK(split.test_rows.size() == 9492);
    CHECK(split.num_queries == 3030);
    std::vector<Place> p;
    double mn = 0, me = 0;
    for (const auto& row : split.test_rows) {
      p.push_back({row[1], std::stod(row[3]), std::stod(row[4]), row[5] == "True"});
      mn += p.back().northing;
      me += p.back().easting;
    }
    mn /= static_cast<double>(p.size());
    me /= static_cast<double>(p.size());
    auto d = Tensor<float>::empty({static_cast<index_t>(p.size()), 2});
    for (std::size_t i = 0; i < p.size(); ++i) {
      d[static_cast<index_t>(2 * i)] = static_cast<float>(p[i].northing - mn);
      d[static_cast<index_t>(2 * i + 1)] = static_cast<float>(p[i].easting - me);
    }
    auto r = evaluate(p, d);
    CHECK(r.num_pairs == 506);
    CHECK(r.ar_at(1) >= 0.9999);
    CHECK(r.ar_at(25) == 1.0);
    CHECK(r.ar_at_1_percent >= 0.9999);
    CHECK(r.mean_top1_error <= 25.0);
    MESSAGE("Oxford descriptor = position: AR@1 " << r.ar_at(1) << ", top-1 error " << r.mean_top1_error << " m");
  }
}
