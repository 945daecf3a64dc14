#pragma once
// Single-sequence place recognition with frame ranges (BEVPlace's KITTI protocol,
// zjuluolun/BEVPlace dataset.py / main.py at 56483fd): the database is a block of early
// frames, the queries a later block that revisits the same roads; a query's positives are
// the database frames within 5 m (strict, d < 5); queries without a positive are skipped;
// exact L2 search; a query counts at N when one of its N nearest database descriptors is a
// positive (Recall@N, N = 1, 5, 10, 20).
//   00: 0..2999 / 3200..4540   02: 0..3399 / 3600..4660   05: 0..999 / 1200..2750   06: 0..599 / 800..1100
// (inclusive ranges, database / queries). Used for both KITTI kinds (BEV images and raw scans).
#include <algorithm>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "mssplace/core/error.hpp"
#include "mssplace/core/geo.hpp"
#include "mssplace/eval/knn.hpp"

namespace mssplace::eval {

/// Inclusive frame ranges and the positive radius.
struct FrameProtocol {
  std::string name;
  index_t db_first = 0, db_last = 0, query_first = 0, query_last = 0;
  double positive_radius = 5.0;
  std::vector<index_t> ns{1, 5, 10, 20};
  nlohmann::ordered_json json() const {
    return {{"name", name}, {"database", {db_first, db_last}}, {"queries", {query_first, query_last}},
            {"positive_radius", positive_radius}, {"recall_at", ns}};
  }
};

/// The sequences BEVPlace's protocol defines.
inline const std::vector<std::string>& bevplace_sequences() {
  static const std::vector<std::string> s{"00", "02", "05", "06"};
  return s;
}

/// BEVPlace's ranges for a KITTI sequence ("00", "02", "05", "06"); ValueError for any other.
inline FrameProtocol bevplace_protocol(const std::string& seq) {
  FrameProtocol p;
  p.name = "bevplace-kitti-" + seq;
  if (seq == "00") p.db_first = 0, p.db_last = 2999, p.query_first = 3200, p.query_last = 4540;
  else if (seq == "02") p.db_first = 0, p.db_last = 3399, p.query_first = 3600, p.query_last = 4660;
  else if (seq == "05") p.db_first = 0, p.db_last = 999, p.query_first = 1200, p.query_last = 2750;
  else if (seq == "06") p.db_first = 0, p.db_last = 599, p.query_first = 800, p.query_last = 1100;
  else fail<ValueError>("unknown KITTI sequence '", seq, "' for BEVPlace's protocol (it defines 00, 02, 05 and 06)");
  return p;
}

struct FrameRecall {
  std::vector<index_t> ns;
  std::vector<double> recall;   ///< recall[i] at ns[i]
  index_t num_queries = 0;      ///< queries with at least one positive (the others are skipped)
  index_t num_database = 0;
  index_t num_skipped = 0;
  std::vector<index_t> top1;    ///< per evaluated query: its nearest database frame

  double at(index_t n) const {
    for (std::size_t i = 0; i < ns.size(); ++i)
      if (ns[i] == n) return recall[i];
    fail<ValueError>("FrameRecall: recall at ", n, " was not computed");
  }
  /// {"recall_at_n": {"1": r, ...}, "num_queries", "num_database", "num_skipped"}.
  nlohmann::ordered_json json() const {
    nlohmann::ordered_json r = nlohmann::ordered_json::object();
    for (std::size_t i = 0; i < ns.size(); ++i) r[std::to_string(ns[i])] = recall[i];
    return {{"recall_at_n", r}, {"num_queries", num_queries}, {"num_database", num_database},
            {"num_skipped", num_skipped}};
  }
};

/// Recall@N of descriptors [frames, D] (row i = frame i) at positions (one per frame).
inline FrameRecall evaluate_frames(const std::vector<Position>& pos, DescriptorView<float> desc, const FrameProtocol& p) {
  const index_t n = static_cast<index_t>(pos.size());
  MSSPLACE_CHECK(desc.rows == n, ShapeError, p.name, ": ", desc.rows, " descriptors for ", n,
                 " frames (one descriptor per frame, frame order)");
  MSSPLACE_CHECK(p.db_first >= 0 && p.db_first <= p.db_last && p.query_first <= p.query_last, ValueError, p.name,
                 ": empty frame range");
  MSSPLACE_CHECK(p.db_last < n && p.query_last < n, ValueError, p.name, ": ranges reach frame ",
                 std::max(p.db_last, p.query_last), " but the sequence has ", n, " frames");
  MSSPLACE_CHECK(!p.ns.empty(), ValueError, p.name, ": no N for Recall@N");
  FrameRecall r;
  r.ns = p.ns;
  r.recall.assign(p.ns.size(), 0.0);
  r.num_database = p.db_last - p.db_first + 1;
  std::vector<index_t> queries;
  for (index_t q = p.query_first; q <= p.query_last; ++q) {
    bool has = false;
    for (index_t d = p.db_first; d <= p.db_last && !has; ++d) has = geo_distance(pos[static_cast<std::size_t>(q)], pos[static_cast<std::size_t>(d)]) < p.positive_radius;
    if (has) queries.push_back(q);
  }
  r.num_queries = static_cast<index_t>(queries.size());
  r.num_skipped = (p.query_last - p.query_first + 1) - r.num_queries;
  if (queries.empty()) return r;
  index_t kmax = 0;
  for (index_t k : p.ns) kmax = std::max(kmax, k);
  std::vector<float> qd(static_cast<std::size_t>(r.num_queries * desc.dim));
  for (std::size_t i = 0; i < queries.size(); ++i)
    std::copy(desc.row(queries[i]), desc.row(queries[i]) + desc.dim, qd.begin() + static_cast<std::ptrdiff_t>(i) * desc.dim);
  const DescriptorView<float> db(desc.row(p.db_first), r.num_database, desc.dim);
  const auto knn = knn_exact(db, DescriptorView<float>(qd.data(), r.num_queries, desc.dim), kmax);
  for (index_t i = 0; i < r.num_queries; ++i) {
    const Position& qp = pos[static_cast<std::size_t>(queries[static_cast<std::size_t>(i)])];
    index_t first_hit = knn.k;  // rank of the first positive among the retrieved
    for (index_t k = 0; k < knn.k && first_hit == knn.k; ++k)
      if (geo_distance(qp, pos[static_cast<std::size_t>(p.db_first + knn.index(i, k))]) < p.positive_radius) first_hit = k;
    for (std::size_t j = 0; j < p.ns.size(); ++j)
      if (first_hit < p.ns[j]) r.recall[j] += 1.0;
    r.top1.push_back(p.db_first + knn.index(i, 0));
  }
  for (double& v : r.recall) v /= static_cast<double>(r.num_queries);
  return r;
}

inline FrameRecall evaluate_frames(const std::vector<Position>& pos, const Tensor<float>& desc, const FrameProtocol& p) {
  MSSPLACE_CHECK(desc.rank() == 2, ShapeError, p.name, ": descriptors have shape ", desc.shape().str(), ", expected [N, D]");
  return evaluate_frames(pos, DescriptorView<float>(desc), p);
}

}  // namespace mssplace::eval
