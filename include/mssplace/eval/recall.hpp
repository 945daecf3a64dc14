#pragma once
// The OpenPlaceRecognition ModelTester protocol (mssplace-reference.md §10,
// gotchas 10 and 16), exactly:
//  * rows are grouped by `track` (lexicographic order, like pandas groupby);
//    for track t the database D_t is every row of t, the queries Q_t the rows
//    of t with in_query;
//  * every ordered pair (i, j), i != j, searches Q_i in D_j by descriptor
//    (squared L2, ties by lower database index);
//  * a retrieved row matches when its 2-D (northing, easting) distance to the
//    query is <= 25 m (inclusive); Q* = queries with at least one database row
//    within 25 m;
//  * T = max(round_half_to_even(|D_j| / 100), 1) (Python round, not std::round:
//    250 -> 2, 251 -> 3, 150 -> 2); K = max(25, T) neighbours are retrieved;
//  * Recall@N (N = 1..25) and Recall@1% = Recall@T are fractions of Q*;
//  * pairs with an empty Q* (or no queries) are skipped; AR@N and AR@1% are the
//    unweighted means over the remaining pairs.
// Documented choices where the reference is silent:
//  * when |D_j| < K, all |D_j| rows are retrieved, so Recall@N for N > |D_j|
//    equals Recall@|D_j| (a query's true match is then always among them);
//  * mean top-1 error = mean over Q* of the geographic distance from the query
//    to its top-1 retrieved row (metres), averaged over the non-empty pairs;
//  * a single track (or no matchable pair) gives num_pairs = 0 and NaN averages
//    (the `mssplace eval` command turns that into an error).
#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include "mssplace/core/geo.hpp"
#include "mssplace/eval/knn.hpp"

namespace mssplace::eval {

/// One row of the test split: where it is and whether it is a query.
struct Place {
  std::string track;
  double northing = 0;
  double easting = 0;
  bool in_query = true;
};

struct EvalOptions {
  double radius = 25.0;            ///< true-match distance in metres (inclusive)
  int max_n = 25;                  ///< Recall@1..max_n
  SearchFn search = exact_search();  ///< descriptor search (exact by default, or hnsw_search())
};

/// Results of one ordered (query track, database track) pair.
struct PairResult {
  int query_track = 0, db_track = 0;  ///< positions in EvalResult::tracks
  index_t num_queries = 0;            ///< |Q_i|
  index_t num_database = 0;           ///< |D_j|
  index_t num_matchable = 0;          ///< |Q*|
  index_t threshold = 1;              ///< T (the 1% rank)
  index_t k = 0;                      ///< neighbours retrieved per query: min(max(max_n, T), |D_j|)
  bool empty = true;                  ///< no matchable query: skipped in the averages
  std::vector<double> recall_at_n;    ///< [max_n] (zeros when empty)
  double recall_at_1_percent = 0;
  double mean_top1_error = std::numeric_limits<double>::quiet_NaN();  ///< metres, over Q*
  // Per-query details (row indices are rows of the input table):
  std::vector<index_t> query_rows;    ///< [num_queries]
  std::vector<index_t> retrieved;     ///< [num_queries * k] rows of D_j, nearest first
  std::vector<float> descriptor_distances;  ///< [num_queries * k] squared L2
  std::vector<double> geo_distances;  ///< [num_queries * k] metres
  std::vector<unsigned char> matches; ///< [num_queries * k] geo distance <= radius
  std::vector<unsigned char> matchable;   ///< [num_queries] query has a true match in D_j
  std::vector<int> first_match;       ///< [num_queries] rank (0-based) of the first match, -1 if none retrieved
};

struct EvalResult {
  std::vector<std::string> tracks;    ///< sorted track names
  std::vector<PairResult> pairs;      ///< every ordered pair i != j, in (i, j) order (empty ones included)
  index_t num_pairs = 0;              ///< non-empty pairs (the ones averaged)
  index_t num_skipped = 0;            ///< empty pairs
  std::vector<double> ar_at_n;        ///< [max_n]
  double ar_at_1_percent = std::numeric_limits<double>::quiet_NaN();
  double mean_top1_error = std::numeric_limits<double>::quiet_NaN();
  double ar_at(int n) const { return ar_at_n.at(static_cast<std::size_t>(n - 1)); }
};

/// Python's round(n / 100) for n >= 0 (round half to even), then max(., 1).
inline index_t one_percent_threshold(index_t db_size) {
  index_t q = db_size / 100;
  const index_t rem = db_size % 100;
  if (rem > 50 || (rem == 50 && (q % 2) == 1)) ++q;
  return std::max<index_t>(q, 1);
}

using mssplace::geo_distance;  // core/geo.hpp: one distance for every place type

namespace detail {
/// Per-pair details and recalls of queries Q (rows) against database D, from the knn rows [offset, offset + |Q|).
inline void fill_pair(PairResult& p, const std::vector<Place>& places, const std::vector<index_t>& Q,
                      const std::vector<index_t>& D, const KnnResult& knn, index_t offset, index_t T, index_t K,
                      int max_n, double radius) {
  const index_t nq = static_cast<index_t>(Q.size()), nd = static_cast<index_t>(D.size());
  p.num_queries = nq;
  p.num_database = nd;
  p.threshold = T;
  p.k = K;
  p.query_rows = Q;
  p.recall_at_n.assign(static_cast<std::size_t>(max_n), 0.0);
  const std::size_t cells = static_cast<std::size_t>(nq * K);
  p.retrieved.resize(cells);
  p.descriptor_distances.resize(cells);
  p.geo_distances.resize(cells);
  p.matches.resize(cells);
  p.matchable.assign(static_cast<std::size_t>(nq), 0);
  p.first_match.assign(static_cast<std::size_t>(nq), -1);
  const double r2 = radius * radius;
  for (index_t a = 0; a < nq; ++a) {
    const Place& q = places[static_cast<std::size_t>(Q[static_cast<std::size_t>(a)])];
    bool any = false;
    for (index_t r : D) {
      const Place& d = places[static_cast<std::size_t>(r)];
      const double dn = q.northing - d.northing, de = q.easting - d.easting;
      // squared-distance prefilter; the decision itself uses the same hypot as geo_distances
      if (dn * dn + de * de <= r2 * (1 + 1e-12) && geo_distance(q, d) <= radius) {
        any = true;
        break;
      }
    }
    p.matchable[static_cast<std::size_t>(a)] = any;
    for (index_t r = 0; r < K; ++r) {
      const std::size_t c = static_cast<std::size_t>(a * K + r);
      const index_t local = knn.index(offset + a, r);
      if (local < 0 || local >= nd) {  // an approximate search may return fewer
        p.retrieved[c] = -1;
        p.descriptor_distances[c] = std::numeric_limits<float>::infinity();
        p.geo_distances[c] = std::numeric_limits<double>::infinity();
        p.matches[c] = 0;
        continue;
      }
      const index_t row = D[static_cast<std::size_t>(local)];
      p.retrieved[c] = row;
      p.descriptor_distances[c] = knn.distance(offset + a, r);
      p.geo_distances[c] = geo_distance(q, places[static_cast<std::size_t>(row)]);
      p.matches[c] = p.geo_distances[c] <= radius;
      if (p.matches[c] && p.first_match[static_cast<std::size_t>(a)] < 0)
        p.first_match[static_cast<std::size_t>(a)] = static_cast<int>(r);
    }
  }
  // Recall over Q* (a retrieved match implies matchable).
  std::vector<index_t> hits(static_cast<std::size_t>(K) + 1, 0);  // hits[r]: first match at rank r
  double err = 0;
  for (index_t a = 0; a < nq; ++a) {
    if (!p.matchable[static_cast<std::size_t>(a)]) continue;
    ++p.num_matchable;
    const int f = p.first_match[static_cast<std::size_t>(a)];
    if (f >= 0) ++hits[static_cast<std::size_t>(f)];
    err += p.geo_distances[static_cast<std::size_t>(a * K)];
  }
  p.empty = p.num_matchable == 0;
  if (p.empty) return;
  const double denom = static_cast<double>(p.num_matchable);
  index_t cum = 0;
  for (int nn = 1; nn <= max_n; ++nn) {
    if (nn <= K) cum += hits[static_cast<std::size_t>(nn - 1)];
    p.recall_at_n[static_cast<std::size_t>(nn - 1)] = static_cast<double>(cum) / denom;
  }
  index_t cum_t = 0;
  for (index_t r = 0; r < std::min(T, K); ++r) cum_t += hits[static_cast<std::size_t>(r)];
  p.recall_at_1_percent = static_cast<double>(cum_t) / denom;
  p.mean_top1_error = err / denom;
}
}  // namespace detail

/// Runs the protocol on precomputed descriptors (row r of `descriptors` belongs to places[r]).
inline EvalResult evaluate(const std::vector<Place>& places, DescriptorView<float> descriptors,
                           const EvalOptions& opt = {}) {
  const index_t n = static_cast<index_t>(places.size());
  MSSPLACE_CHECK(descriptors.rows == n, ShapeError, "evaluate: ", descriptors.rows, " descriptor rows for ", n,
                 " table rows (they must match one to one, in the table's order)");
  MSSPLACE_CHECK(n == 0 || descriptors.dim >= 1, ShapeError, "evaluate: descriptors have dimension 0");
  MSSPLACE_CHECK(opt.max_n >= 1, ValueError, "evaluate: max_n must be >= 1, got ", opt.max_n);
  MSSPLACE_CHECK(opt.radius > 0 && std::isfinite(opt.radius), ValueError, "evaluate: radius must be positive, got ",
                 opt.radius);
  MSSPLACE_CHECK(static_cast<bool>(opt.search), ValueError, "evaluate: no search function");
  for (index_t r = 0; r < n; ++r) {
    const auto& p = places[static_cast<std::size_t>(r)];
    MSSPLACE_CHECK(std::isfinite(p.northing) && std::isfinite(p.easting), ValueError, "evaluate: row ", r,
                   " has a non-finite position");
    for (index_t c = 0; c < descriptors.dim; ++c)
      MSSPLACE_CHECK(std::isfinite(descriptors.row(r)[c]), ValueError, "evaluate: descriptor of row ", r,
                     " (track ", p.track, ") has a non-finite value (", descriptors.row(r)[c], ") in column ", c);
  }

  EvalResult res;
  const int max_n = opt.max_n;
  res.ar_at_n.assign(static_cast<std::size_t>(max_n), std::numeric_limits<double>::quiet_NaN());
  // Group by track, lexicographically.
  std::map<std::string, std::vector<index_t>> groups;
  for (index_t r = 0; r < n; ++r) groups[places[static_cast<std::size_t>(r)].track].push_back(r);
  std::vector<std::vector<index_t>> db_rows, q_rows;
  for (auto& [name, rows] : groups) {
    res.tracks.push_back(name);
    std::vector<index_t> q;
    for (index_t r : rows)
      if (places[static_cast<std::size_t>(r)].in_query) q.push_back(r);
    db_rows.push_back(rows);
    q_rows.push_back(std::move(q));
  }
  const int nt = static_cast<int>(res.tracks.size());
  const index_t dim = descriptors.dim;
  auto gather = [&](const std::vector<index_t>& rows) {
    std::vector<float> out(rows.size() * static_cast<std::size_t>(dim));
    for (std::size_t i = 0; i < rows.size(); ++i)
      std::copy_n(descriptors.row(rows[i]), dim, out.data() + i * static_cast<std::size_t>(dim));
    return out;
  };

  // Pairs in (i, j) order; filled per database track j (one search for all other tracks' queries).
  std::vector<int> pair_of(static_cast<std::size_t>(nt * nt), -1);
  for (int i = 0; i < nt; ++i)
    for (int j = 0; j < nt; ++j)
      if (i != j) {
        pair_of[static_cast<std::size_t>(i * nt + j)] = static_cast<int>(res.pairs.size());
        PairResult p;
        p.query_track = i;
        p.db_track = j;
        res.pairs.push_back(std::move(p));
      }

  for (int j = 0; j < nt; ++j) {
    const auto& D = db_rows[static_cast<std::size_t>(j)];
    const index_t nd = static_cast<index_t>(D.size());
    const index_t T = one_percent_threshold(nd);
    const index_t K = std::min<index_t>(std::max<index_t>(max_n, T), nd);
    std::vector<index_t> all_q;
    for (int i = 0; i < nt; ++i)
      if (i != j) all_q.insert(all_q.end(), q_rows[static_cast<std::size_t>(i)].begin(), q_rows[static_cast<std::size_t>(i)].end());
    KnnResult knn;
    if (!all_q.empty()) {
      const auto dbv = gather(D), qv = gather(all_q);
      knn = opt.search(DescriptorView<float>(dbv.data(), nd, dim),
                       DescriptorView<float>(qv.data(), static_cast<index_t>(all_q.size()), dim), K);
      MSSPLACE_CHECK(knn.num_queries == static_cast<index_t>(all_q.size()) && knn.k == K, ValueError,
                     "evaluate: the search returned ", knn.num_queries, " x ", knn.k, " neighbours, expected ",
                     all_q.size(), " x ", K);
    }
    // Query offsets of each track inside all_q, then one task per query track.
    std::vector<index_t> offsets(static_cast<std::size_t>(nt), 0);
    for (int i = 0, off = 0; i < nt; ++i) {
      offsets[static_cast<std::size_t>(i)] = off;
      if (i != j) off += static_cast<int>(q_rows[static_cast<std::size_t>(i)].size());
    }
    parallel_for(0, nt, [&](index_t ii) {
      const int i = static_cast<int>(ii);
      if (i == j) return;
      PairResult& p = res.pairs[static_cast<std::size_t>(pair_of[static_cast<std::size_t>(i * nt + j)])];
      detail::fill_pair(p, places, q_rows[static_cast<std::size_t>(i)], D, knn, offsets[static_cast<std::size_t>(i)], T, K,
                max_n, opt.radius);
    });
  }

  // Unweighted mean over non-empty pairs.
  std::vector<double> sum(static_cast<std::size_t>(max_n), 0.0);
  double sum1p = 0, sum_err = 0;
  for (const auto& p : res.pairs) {
    if (p.empty) {
      ++res.num_skipped;
      continue;
    }
    ++res.num_pairs;
    for (int nn = 0; nn < max_n; ++nn) sum[static_cast<std::size_t>(nn)] += p.recall_at_n[static_cast<std::size_t>(nn)];
    sum1p += p.recall_at_1_percent;
    sum_err += p.mean_top1_error;
  }
  if (res.num_pairs > 0) {
    const double m = static_cast<double>(res.num_pairs);
    for (int nn = 0; nn < max_n; ++nn) res.ar_at_n[static_cast<std::size_t>(nn)] = sum[static_cast<std::size_t>(nn)] / m;
    res.ar_at_1_percent = sum1p / m;
    res.mean_top1_error = sum_err / m;
  }
  return res;
}

inline EvalResult evaluate(const std::vector<Place>& places, const Tensor<float>& descriptors,
                           const EvalOptions& opt = {}) {
  MSSPLACE_CHECK(descriptors.rank() == 2, ShapeError, "evaluate: descriptors have shape ", descriptors.shape().str(),
                 ", expected [N, D]");
  return evaluate(places, DescriptorView<float>(descriptors), opt);
}

/// The model-and-dataset path: fn(begin, end) returns the descriptors [end - begin, D] of rows
/// [begin, end) of the test table (a model in eval mode over a dataset); called in batches.
using DescriptorFn = std::function<Tensor<float>(index_t begin, index_t end)>;

inline Tensor<float> compute_descriptors(index_t rows, const DescriptorFn& fn, index_t batch = 32) {
  MSSPLACE_CHECK(batch >= 1, ValueError, "compute_descriptors: batch must be >= 1, got ", batch);
  std::vector<float> all;
  index_t dim = -1;
  for (index_t b = 0; b < rows; b += batch) {
    const index_t e = std::min(rows, b + batch);
    Tensor<float> d = fn(b, e);
    MSSPLACE_CHECK(d.rank() == 2 && d.dim(0) == e - b && (dim < 0 || d.dim(1) == dim), ShapeError,
                   "compute_descriptors: rows [", b, ", ", e, ") gave shape ", d.shape().str(), ", expected [", e - b,
                   ", ", dim < 0 ? std::string("D") : std::to_string(dim), "]");
    dim = d.dim(1);
    all.insert(all.end(), d.data(), d.data() + d.numel());
  }
  return Tensor<float>::from({rows, std::max<index_t>(dim, 0)}, all);
}

inline EvalResult evaluate_model(const std::vector<Place>& places, const DescriptorFn& fn, const EvalOptions& opt = {},
                                 index_t batch = 32) {
  return evaluate(places, compute_descriptors(static_cast<index_t>(places.size()), fn, batch), opt);
}

}  // namespace mssplace::eval
