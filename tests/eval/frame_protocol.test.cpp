// BEVPlace's frame protocol against a brute-force reference written here (every query,
// every database frame, sorted by L2 distance), its ranges, bad input, and on the real
// sequence 06 the raw-pixel reference descriptor (issue 14 quotes R@1 0.95).
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <mssplace/eval/frame_protocol.hpp>
#include <mssplace/models/raw_pixels.hpp>
#include <numeric>

#include "support/testing.hpp"

using namespace mssplace;

namespace {

// Recall@N the slow way: for each query frame with a database frame within r, rank the whole
// database by squared L2 (ties: lower index), hit at N when one of the first N is within r.
std::vector<double> brute_force(const std::vector<Position>& pos, const Tensor<float>& d, const eval::FrameProtocol& p,
                                index_t& queries) {
  std::vector<double> hits(p.ns.size(), 0.0);
  queries = 0;
  for (index_t q = p.query_first; q <= p.query_last; ++q) {
    std::vector<index_t> db;
    bool has = false;
    for (index_t j = p.db_first; j <= p.db_last; ++j) {
      db.push_back(j);
      has = has || std::hypot(pos[q].northing - pos[j].northing, pos[q].easting - pos[j].easting) < p.positive_radius;
    }
    if (!has) continue;
    ++queries;
    auto dist = [&](index_t j) {
      double s = 0;
      for (index_t k = 0; k < d.dim(1); ++k) s += double(d.at(q, k) - d.at(j, k)) * double(d.at(q, k) - d.at(j, k));
      return s;
    };
    std::stable_sort(db.begin(), db.end(), [&](index_t a, index_t b) { return dist(a) < dist(b); });
    for (std::size_t n = 0; n < p.ns.size(); ++n)
      for (index_t r = 0; r < std::min<index_t>(p.ns[n], static_cast<index_t>(db.size())); ++r)
        if (std::hypot(pos[q].northing - pos[db[r]].northing, pos[q].easting - pos[db[r]].easting) < p.positive_radius) {
          hits[n] += 1;
          break;
        }
  }
  for (double& h : hits) h /= std::max<index_t>(queries, 1);
  return hits;
}

}  // namespace

TEST_CASE("frame_protocol: BEVPlace's ranges, and unknown sequences refused") {
  const auto p = eval::bevplace_protocol("02");
  CHECK(p.db_first == 0);
  CHECK(p.db_last == 3399);
  CHECK(p.query_first == 3600);
  CHECK(p.query_last == 4660);
  CHECK(eval::bevplace_protocol("00").query_last == 4540);
  CHECK(eval::bevplace_protocol("05").query_first == 1200);
  CHECK(eval::bevplace_protocol("06").db_last == 599);
  CHECK(p.positive_radius == 5.0);
  CHECK(p.ns == std::vector<index_t>{1, 5, 10, 20});
  CHECK_THROWS_WITH_AS(eval::bevplace_protocol("08"), doctest::Contains("unknown KITTI sequence '08'"), ValueError);
}

TEST_CASE("frame_protocol: recall equals a brute-force reference on a random trajectory") {
  Rng rng(11);
  for (int trial = 0; trial < 5; ++trial) {
    const index_t n = 120;
    std::vector<Position> pos;
    for (index_t i = 0; i < n; ++i) pos.push_back({rng.uniform(0, 40), rng.uniform(0, 40)});
    // descriptors: the position plus noise, so some queries hit and some miss
    Tensor<float> d({n, 3});
    for (index_t i = 0; i < n; ++i) {
      d.at(i, 0) = static_cast<float>(pos[i].northing + rng.normal(0, 6));
      d.at(i, 1) = static_cast<float>(pos[i].easting + rng.normal(0, 6));
      d.at(i, 2) = static_cast<float>(rng.normal(0, 3));
    }
    eval::FrameProtocol p;
    p.name = "random";
    p.db_first = 5, p.db_last = 69, p.query_first = 80, p.query_last = 119;
    p.ns = {1, 2, 5, 10, 20};
    index_t q = 0;
    const auto ref = brute_force(pos, d, p, q);
    const auto r = eval::evaluate_frames(pos, d, p);
    CHECK(r.num_queries == q);
    CHECK(r.num_database == 65);
    CHECK(r.num_skipped == 40 - q);
    CHECK(q > 0);
    for (std::size_t k = 0; k < p.ns.size(); ++k) CHECK(r.recall[k] == doctest::Approx(ref[k]).epsilon(1e-12));
    CHECK(r.recall.front() < r.recall.back());  // the noise makes the test meaningful
    CHECK(r.json()["recall_at_n"]["5"].get<double>() == doctest::Approx(ref[2]));
  }
}

TEST_CASE("frame_protocol: bad input") {
  std::vector<Position> pos(10);
  Tensor<float> d({9, 2});
  eval::FrameProtocol p;
  p.name = "t";
  p.db_first = 0, p.db_last = 3, p.query_first = 5, p.query_last = 9;
  CHECK_THROWS_WITH_AS(eval::evaluate_frames(pos, d, p), doctest::Contains("9 descriptors for 10 frames"), ShapeError);
  p.query_last = 10;
  CHECK_THROWS_WITH_AS(eval::evaluate_frames(pos, Tensor<float>({10, 2}), p), doctest::Contains("reach frame 10"), ValueError);
  p.query_last = 9;
  Tensor<float> nan({10, 2});
  nan.at(6, 1) = std::nanf("");
  CHECK_THROWS_AS(eval::evaluate_frames(pos, nan, p), ValueError);
}

TEST_CASE("frame_protocol: raw pixels on the real sequence 06 (issue 14: R@1 0.95)") {
  const std::string root = testing::shared_data("bevplace_kitti_bev/KITTI");
  if (root.empty()) {
    MESSAGE("skipped: ../shared/data/bevplace_kitti_bev/KITTI is absent");
    return;
  }
  const auto seq = data::open_kitti_bev(root, "06");
  const auto r = eval::evaluate_frames(seq.positions(), raw_pixel_descriptors(seq.load_all(), 4),
                                       eval::bevplace_protocol("06"));
  CHECK(r.num_database == 600);
  CHECK(r.num_queries == 270);  // 301 queries, 31 without a database frame within 5 m
  CHECK(r.at(1) == doctest::Approx(0.9519).epsilon(1e-3));
  CHECK(r.at(20) == doctest::Approx(0.9741).epsilon(1e-3));
}
