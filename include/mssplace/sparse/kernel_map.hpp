#pragma once
// Kernel maps: for each kernel index k the list of (in_row, out_row) pairs a
// sparse convolution connects (MinkowskiEngine 0.5.4 semantics, reference §6):
//   * offsets along an axis at offset stride s: K odd -> (k - K/2)*s (centred),
//     K even -> k*s (0..K-1 times s, positive direction);
//   * linear kernel index x fastest: k = k_1 + K*k_2 + K^2*k_3;
//   * forward conv: in = out + delta_k looked up in the input map (delta at the
//     input stride); transposed conv: out = in + delta_k with delta at the output
//     stride, i.e. the forward map from the output map to the input map, swapped.
// Builders use the structure of the two common cases: a stride-1 map onto itself
// is symmetric (the pairs of -delta are the swapped pairs of +delta, so half the
// lookups), and a kernel equal to the stride tiles space (each input row has
// exactly one parent: one lookup per input row instead of K^D per output row).
#include <algorithm>
#include <array>
#include <cstdint>
#include <vector>

#include "mssplace/core/parallel.hpp"
#include "mssplace/sparse/coordinate_map.hpp"

namespace mssplace::sparse {

/// Which convolution a kernel map is for (the coordinate manager's cache key besides the maps).
struct KernelSpec {
  int kernel = 3;           ///< K per axis
  int stride = 1;           ///< S per axis (output stride = input stride * S; transposed: divided by S)
  bool transposed = false;
  friend bool operator==(const KernelSpec&, const KernelSpec&) = default;
};

/// K^D.
constexpr int kernel_volume(int kernel, int dim) {
  int v = 1;
  for (int i = 0; i < dim; ++i) v *= kernel;
  return v;
}

/// Offset of kernel index k (x fastest) at offset stride s, as D integers.
template <int D>
std::array<std::int32_t, D> kernel_offset(int k, int kernel, int s) {
  std::array<std::int32_t, D> d{};
  for (int a = 0; a < D; ++a) {
    const int ka = k % kernel;
    k /= kernel;
    d[static_cast<std::size_t>(a)] = (kernel % 2 ? ka - kernel / 2 : ka) * s;
  }
  return d;
}

/// The (in, out) row pairs of every kernel index, stored flat: pairs of k are
/// [begin[k], begin[k+1]) of in_rows / out_rows.
struct KernelMap {
  int volume = 0;
  std::vector<std::int64_t> begin;  ///< size volume + 1
  std::vector<std::int32_t> in_rows, out_rows;
  index_t n_in = 0, n_out = 0;
  int identity_k = -1;      ///< k whose pairs are (r, r) for every row (stride-1 map onto itself), else -1
  bool in_unique = false;   ///< every input row occurs in at most one pair (all k together)
  bool out_unique = false;  ///< every output row occurs in at most one pair

  index_t pairs(int k) const { return begin[static_cast<std::size_t>(k) + 1] - begin[static_cast<std::size_t>(k)]; }
  index_t total_pairs() const { return static_cast<index_t>(in_rows.size()); }
  const std::int32_t* in(int k) const { return in_rows.data() + begin[static_cast<std::size_t>(k)]; }
  const std::int32_t* out(int k) const { return out_rows.data() + begin[static_cast<std::size_t>(k)]; }

  /// The same connections with the roles of input and output exchanged.
  KernelMap swapped() const {
    KernelMap m = *this;
    std::swap(m.in_rows, m.out_rows);
    std::swap(m.n_in, m.n_out);
    std::swap(m.in_unique, m.out_unique);
    return m;
  }
};

namespace detail {
inline KernelMap assemble(int volume, std::vector<std::vector<std::int32_t>>& in,
                          std::vector<std::vector<std::int32_t>>& out, index_t n_in, index_t n_out) {
  KernelMap m;
  m.volume = volume;
  m.n_in = n_in;
  m.n_out = n_out;
  m.begin.assign(static_cast<std::size_t>(volume) + 1, 0);
  for (int k = 0; k < volume; ++k)
    m.begin[static_cast<std::size_t>(k) + 1] = m.begin[static_cast<std::size_t>(k)] + static_cast<std::int64_t>(in[static_cast<std::size_t>(k)].size());
  m.in_rows.resize(static_cast<std::size_t>(m.begin.back()));
  m.out_rows.resize(static_cast<std::size_t>(m.begin.back()));
  for (int k = 0; k < volume; ++k) {
    std::copy(in[static_cast<std::size_t>(k)].begin(), in[static_cast<std::size_t>(k)].end(), m.in_rows.begin() + m.begin[static_cast<std::size_t>(k)]);
    std::copy(out[static_cast<std::size_t>(k)].begin(), out[static_cast<std::size_t>(k)].end(), m.out_rows.begin() + m.begin[static_cast<std::size_t>(k)]);
  }
  return m;
}
}  // namespace detail

namespace detail {
/// Rows of a map grouped by batch index, row order kept (counting sort): sample b owns
/// rows[first[b], first[b + 1]).
template <int D>
void group_by_sample(const CoordinateMap<D>& m, int batch, std::vector<index_t>& first, std::vector<std::int32_t>& rows) {
  first.assign(static_cast<std::size_t>(batch) + 1, 0);
  for (index_t r = 0; r < m.size(); ++r) ++first[static_cast<std::size_t>(m.batch_of(r)) + 1];
  for (int b = 0; b < batch; ++b) first[static_cast<std::size_t>(b) + 1] += first[static_cast<std::size_t>(b)];
  std::vector<index_t> pos(first.begin(), first.end() - 1);
  rows.resize(static_cast<std::size_t>(m.size()));
  for (index_t r = 0; r < m.size(); ++r) rows[static_cast<std::size_t>(pos[static_cast<std::size_t>(m.batch_of(r))]++)] = static_cast<std::int32_t>(r);
}
template <int D>
int num_samples(const CoordinateMap<D>& m) {
  std::int32_t b = -1;
  for (index_t r = 0; r < m.size(); ++r) b = std::max(b, m.batch_of(r));
  return b + 1;
}
}  // namespace detail

/// Forward-convolution kernel map: pairs (in, out) with in = out + delta_k, delta at
/// offset stride `s` (the input map's stride). `same` says in_map and out_map are one map.
/// Pairs of each k come in sample order, then output row order.
///
/// Lookups go to one small hash table per sample (built here from the input rows of that
/// sample): a few hundred KiB stay in L2, while a table of the whole batch (tens of MiB at
/// batch 128) misses cache on nearly every lookup and made map building superlinear in
/// the batch size. Work is split into pieces of output rows of one sample; threads take
/// contiguous runs of pieces, so concatenating their lists in thread order keeps the order.
template <int D>
KernelMap build_kernel_map(const CoordinateMap<D>& in_map, const CoordinateMap<D>& out_map, int kernel, int s,
                           bool same) {
  constexpr int W = D + 1;
  constexpr index_t piece_rows = 1024;
  const int V = kernel_volume(kernel, D);
  const index_t n_out = out_map.size();
  const bool symmetric = same && kernel % 2 == 1;
  const int center = (V - 1) / 2;
  const int n_scan = symmetric ? center : V;  // symmetric: the other half are the swapped pairs
  std::vector<std::array<std::int32_t, D>> delta(static_cast<std::size_t>(n_scan));
  for (int k = 0; k < n_scan; ++k) delta[static_cast<std::size_t>(k)] = kernel_offset<D>(k, kernel, s);

  const int batch = std::max(detail::num_samples(in_map), detail::num_samples(out_map));
  std::vector<index_t> in_first, out_first;
  std::vector<std::int32_t> in_by_sample, out_by_sample;
  detail::group_by_sample(in_map, batch, in_first, in_by_sample);
  detail::group_by_sample(out_map, batch, out_first, out_by_sample);
  const bool per_sample = batch > 1;  // one sample: in_map itself is the table
  std::vector<CoordinateMap<D>> tables(per_sample ? static_cast<std::size_t>(batch) : 0);
  parallel_for(0, static_cast<std::int64_t>(tables.size()), [&](std::int64_t b) {
    auto& t = tables[static_cast<std::size_t>(b)];
    const index_t lo = in_first[static_cast<std::size_t>(b)], hi = in_first[static_cast<std::size_t>(b) + 1];
    t.reserve(hi - lo);
    for (index_t i = lo; i < hi; ++i) t.insert(in_map.row(in_by_sample[static_cast<std::size_t>(i)]));
  });
  struct Piece {
    int b;
    index_t lo, hi;  // range of out_by_sample
  };
  std::vector<Piece> pieces;
  for (int b = 0; b < batch; ++b)
    for (index_t lo = out_first[static_cast<std::size_t>(b)]; lo < out_first[static_cast<std::size_t>(b) + 1]; lo += piece_rows)
      pieces.push_back({b, lo, std::min(lo + piece_rows, out_first[static_cast<std::size_t>(b) + 1])});

  using Lists = std::vector<std::vector<std::int32_t>>;
  const auto nt = static_cast<std::size_t>(std::max(1, num_threads()));
  std::vector<Lists> tin(nt, Lists(static_cast<std::size_t>(V))), tout(nt, Lists(static_cast<std::size_t>(V)));
  const int used = parallel_chunks(static_cast<std::int64_t>(pieces.size()), [&](int t, std::int64_t lo, std::int64_t hi) {
    if (lo >= hi) return;
    auto& ik = tin[static_cast<std::size_t>(t)];
    auto& ok = tout[static_cast<std::size_t>(t)];
    const auto guess = static_cast<std::size_t>((pieces[static_cast<std::size_t>(hi - 1)].hi - pieces[static_cast<std::size_t>(lo)].lo) / 4 + 16);
    for (int k = 0; k < n_scan; ++k) {
      ik[static_cast<std::size_t>(k)].reserve(guess);
      ok[static_cast<std::size_t>(k)].reserve(guess);
    }
    std::array<std::int32_t, W> q;
    for (std::int64_t p = lo; p < hi; ++p) {
      const Piece& pc = pieces[static_cast<std::size_t>(p)];
      const CoordinateMap<D>& table = per_sample ? tables[static_cast<std::size_t>(pc.b)] : in_map;
      const std::int32_t* global = in_by_sample.data() + in_first[static_cast<std::size_t>(pc.b)];  // local row -> map row
      for (index_t i = pc.lo; i < pc.hi; ++i) {
        const std::int32_t o = out_by_sample[static_cast<std::size_t>(i)];
        const std::int32_t* c = out_map.row(o);
        q[0] = c[0];
        for (int k = 0; k < n_scan; ++k) {
          const auto& d = delta[static_cast<std::size_t>(k)];
          for (int a = 0; a < D; ++a) q[static_cast<std::size_t>(a) + 1] = c[a + 1] + d[static_cast<std::size_t>(a)];
          const std::int32_t r = table.find(q.data());
          if (r < 0) continue;
          ik[static_cast<std::size_t>(k)].push_back(per_sample ? global[r] : r);
          ok[static_cast<std::size_t>(k)].push_back(o);
        }
      }
    }
  });
  Lists in(static_cast<std::size_t>(V)), out(static_cast<std::size_t>(V));
  for (int k = 0; k < n_scan; ++k)
    for (int t = 0; t < used; ++t) {
      const auto u = static_cast<std::size_t>(k);
      in[u].insert(in[u].end(), tin[static_cast<std::size_t>(t)][u].begin(), tin[static_cast<std::size_t>(t)][u].end());
      out[u].insert(out[u].end(), tout[static_cast<std::size_t>(t)][u].begin(), tout[static_cast<std::size_t>(t)][u].end());
    }
  if (symmetric) {
    // delta_{V-1-k} = -delta_k: in = out - delta_k  <=>  out' = in' + delta_k, the swapped pairs.
    for (int k = 0; k < center; ++k) {
      in[static_cast<std::size_t>(V - 1 - k)] = out[static_cast<std::size_t>(k)];
      out[static_cast<std::size_t>(V - 1 - k)] = in[static_cast<std::size_t>(k)];
    }
    auto& ic = in[static_cast<std::size_t>(center)];
    auto& oc = out[static_cast<std::size_t>(center)];
    ic.resize(static_cast<std::size_t>(n_out));
    oc.resize(static_cast<std::size_t>(n_out));
    for (index_t r = 0; r < n_out; ++r) ic[static_cast<std::size_t>(r)] = oc[static_cast<std::size_t>(r)] = static_cast<std::int32_t>(r);
  }
  KernelMap m = detail::assemble(V, in, out, in_map.size(), n_out);
  if (symmetric) m.identity_k = center;
  if (V == 1) m.in_unique = m.out_unique = true;
  return m;
}

/// Kernel map of a conv whose kernel equals its stride (K even, e.g. k2 s2): every input
/// site f at stride s has exactly one output o = floor(f / (s*K)) * (s*K) and one kernel
/// index, k_a = (f_a - o_a) / s. One lookup per input row.
template <int D>
KernelMap build_tiling_kernel_map(const CoordinateMap<D>& in_map, const CoordinateMap<D>& out_map, int kernel,
                                  int s) {
  constexpr int W = D + 1;
  const int V = kernel_volume(kernel, D);
  const std::int64_t so = std::int64_t{s} * kernel;
  const index_t n_in = in_map.size();
  std::vector<std::int32_t> out_of(static_cast<std::size_t>(n_in)), k_of(static_cast<std::size_t>(n_in));
  std::vector<std::int64_t> count(static_cast<std::size_t>(V), 0);
  std::array<std::int32_t, W> q;
  for (index_t f = 0; f < n_in; ++f) {
    const std::int32_t* c = in_map.row(f);
    q[0] = c[0];
    int k = 0, mul = 1;
    for (int a = 0; a < D; ++a) {
      const std::int64_t o = floor_div(c[a + 1], so) * so;
      q[static_cast<std::size_t>(a) + 1] = static_cast<std::int32_t>(o);
      k += static_cast<int>((c[a + 1] - o) / s) * mul;
      mul *= kernel;
    }
    out_of[static_cast<std::size_t>(f)] = out_map.find(q.data());
    k_of[static_cast<std::size_t>(f)] = k;
    if (out_of[static_cast<std::size_t>(f)] >= 0) ++count[static_cast<std::size_t>(k)];
  }
  KernelMap m;
  m.volume = V;
  m.n_in = n_in;
  m.n_out = out_map.size();
  m.begin.assign(static_cast<std::size_t>(V) + 1, 0);
  for (int k = 0; k < V; ++k) m.begin[static_cast<std::size_t>(k) + 1] = m.begin[static_cast<std::size_t>(k)] + count[static_cast<std::size_t>(k)];
  m.in_rows.resize(static_cast<std::size_t>(m.begin.back()));
  m.out_rows.resize(static_cast<std::size_t>(m.begin.back()));
  std::vector<std::int64_t> pos(m.begin.begin(), m.begin.end() - 1);
  for (index_t f = 0; f < n_in; ++f) {
    const std::int32_t o = out_of[static_cast<std::size_t>(f)];
    if (o < 0) continue;
    const auto p = static_cast<std::size_t>(pos[static_cast<std::size_t>(k_of[static_cast<std::size_t>(f)])]++);
    m.in_rows[p] = static_cast<std::int32_t>(f);
    m.out_rows[p] = o;
  }
  m.in_unique = true;
  return m;
}

/// Output map of a strided conv: unique floor(c / s') * s' over the input sites, in order of
/// first occurrence (s' = the new tensor stride).
template <int D>
CoordinateMap<D> strided_map(const CoordinateMap<D>& in_map, int new_stride) {
  constexpr int W = D + 1;
  CoordinateMap<D> m(new_stride);
  m.reserve(in_map.size() / 2 + 16);
  std::array<std::int32_t, W> q;
  for (index_t r = 0; r < in_map.size(); ++r) {
    const std::int32_t* c = in_map.row(r);
    q[0] = c[0];
    for (int a = 0; a < D; ++a)
      q[static_cast<std::size_t>(a) + 1] = static_cast<std::int32_t>(floor_div(c[a + 1], new_stride) * new_stride);
    m.insert(q.data());
  }
  return m;
}

/// Output map of a transposed conv when none exists at the target stride: every input
/// site plus every kernel offset at the output stride (MinkowskiEngine's generation rule).
template <int D>
CoordinateMap<D> transposed_map(const CoordinateMap<D>& in_map, int kernel, int out_stride) {
  constexpr int W = D + 1;
  const int V = kernel_volume(kernel, D);
  CoordinateMap<D> m(out_stride);
  m.reserve(in_map.size() * V);
  std::array<std::int32_t, W> q;
  for (index_t r = 0; r < in_map.size(); ++r) {
    const std::int32_t* c = in_map.row(r);
    q[0] = c[0];
    for (int k = 0; k < V; ++k) {
      const auto d = kernel_offset<D>(k, kernel, out_stride);
      for (int a = 0; a < D; ++a) q[static_cast<std::size_t>(a) + 1] = c[a + 1] + d[static_cast<std::size_t>(a)];
      m.insert(q.data());
    }
  }
  return m;
}

}  // namespace mssplace::sparse
