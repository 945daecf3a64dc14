#pragma once
// Reading a test table and writing evaluation results:
//  * load_places(csv): columns `track`, `northing`, `easting` (required) and
//    `in_query` (true/false, True/False or 1/0; all true when absent);
//  * to_json(result): ar_at_n (max_n fractions), ar_at_1, ar_at_1_percent,
//    num_pairs, num_skipped, mean_top1_error, tracks and one entry per ordered
//    pair (recall_at_n, recall_at_1_percent, sizes, skipped flag);
//  * format_table(result): the printed summary, percentages truncated to two
//    decimals like the MSSPlace evaluation script (gotcha 17).
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "mssplace/eval/recall.hpp"
#include "mssplace/io/csv.hpp"

namespace mssplace::eval {

inline std::vector<Place> load_places(const io::CsvTable& t) {
  const int ct = t.column("track"), cn = t.column("northing"), ce = t.column("easting");
  const int cq = t.find("in_query");
  std::vector<Place> out(t.size());
  for (std::size_t r = 0; r < t.size(); ++r) {
    Place& p = out[r];
    p.track = t.at(r, ct);
    MSSPLACE_CHECK(!p.track.empty(), IoError, t.path(), ": line ", r + 2, ": empty track name");
    p.northing = t.number(r, cn);
    p.easting = t.number(r, ce);
    p.in_query = cq < 0 ? true : t.boolean(r, cq);
  }
  return out;
}
inline std::vector<Place> load_places(const std::string& csv_path) { return load_places(io::read_csv(csv_path)); }

namespace detail {
inline nlohmann::ordered_json number_or_null(double v) {
  return std::isfinite(v) ? nlohmann::ordered_json(v) : nlohmann::ordered_json();
}
}  // namespace detail

/// JSON summary; with details, each pair also lists its per-query retrievals.
inline nlohmann::ordered_json to_json(const EvalResult& r, bool details = false) {
  nlohmann::ordered_json j;
  nlohmann::ordered_json ar = nlohmann::ordered_json::array();
  for (double v : r.ar_at_n) ar.push_back(detail::number_or_null(v));
  j["ar_at_n"] = ar;
  j["ar_at_1"] = r.ar_at_n.empty() ? nlohmann::ordered_json() : detail::number_or_null(r.ar_at_n[0]);
  j["ar_at_1_percent"] = detail::number_or_null(r.ar_at_1_percent);
  j["num_pairs"] = r.num_pairs;
  j["num_skipped"] = r.num_skipped;
  j["mean_top1_error"] = detail::number_or_null(r.mean_top1_error);
  j["tracks"] = r.tracks;
  nlohmann::ordered_json pairs = nlohmann::ordered_json::array();
  for (const auto& p : r.pairs) {
    nlohmann::ordered_json e;
    e["query_track"] = r.tracks[static_cast<std::size_t>(p.query_track)];
    e["db_track"] = r.tracks[static_cast<std::size_t>(p.db_track)];
    e["num_queries"] = p.num_queries;
    e["num_database"] = p.num_database;
    e["num_matchable"] = p.num_matchable;
    e["threshold"] = p.threshold;
    e["skipped"] = p.empty;
    e["recall_at_n"] = p.recall_at_n;
    e["recall_at_1"] = p.recall_at_n.empty() ? 0.0 : p.recall_at_n[0];
    e["recall_at_1_percent"] = p.recall_at_1_percent;
    e["mean_top1_error"] = detail::number_or_null(p.mean_top1_error);
    if (details) {
      e["query_rows"] = p.query_rows;
      e["k"] = p.k;
      e["retrieved"] = p.retrieved;
      e["first_match"] = p.first_match;
    }
    pairs.push_back(std::move(e));
  }
  j["pairs"] = pairs;
  return j;
}

/// Percent, truncated (not rounded) to two decimals.
inline std::string percent_truncated(double fraction) {
  if (!std::isfinite(fraction)) return "n/a";
  const double v = std::floor(fraction * 10000.0 + 1e-9) / 100.0;
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f", v);
  return buf;
}

inline std::string format_table(const EvalResult& r) {
  std::string s;
  char buf[160];
  std::snprintf(buf, sizeof buf, "tracks: %zu  ordered pairs: %zu  evaluated: %lld  skipped (no true match): %lld\n",
                r.tracks.size(), r.pairs.size(), static_cast<long long>(r.num_pairs),
                static_cast<long long>(r.num_skipped));
  s += buf;
  s += "metric      value (%)\n";
  for (int n : {1, 2, 3, 4, 5, 10, 15, 20, 25})
    if (n <= static_cast<int>(r.ar_at_n.size())) {
      std::snprintf(buf, sizeof buf, "AR@%-8d %s\n", n, percent_truncated(r.ar_at(n)).c_str());
      s += buf;
    }
  std::snprintf(buf, sizeof buf, "AR@1%%       %s\n", percent_truncated(r.ar_at_1_percent).c_str());
  s += buf;
  if (std::isfinite(r.mean_top1_error)) {
    std::snprintf(buf, sizeof buf, "top-1 error %.2f m (mean over matchable queries)\n", r.mean_top1_error);
    s += buf;
  }
  return s;
}

}  // namespace mssplace::eval
