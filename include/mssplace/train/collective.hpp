#pragma once
// Collective: the few collective operations data-parallel training needs
// (rank/size, all-gather of descriptor rows, sum of gradients, broadcast of the
// start state, an all-gather of one integer for consistency checks). The
// Trainer only talks to this interface; LocalCollective is the one-process
// case (every operation is a copy or nothing) and train/mpi_collective.hpp
// implements it with MPI (built with MSSPLACE_WITH_MPI). mssplace does not
// implement any transport of its own.
#include <algorithm>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "mssplace/core/error.hpp"
#include "mssplace/core/tensor.hpp"

namespace mssplace {

/// [begin, end) of rank r's slice of n items over `size` ranks: the first n % size ranks get one more.
struct Slice {
  index_t begin = 0, end = 0;
  index_t size() const { return end - begin; }
};
inline Slice rank_slice(index_t n, int size, int r) {
  const index_t base = n / size, rem = n % size;
  const index_t b = r * base + std::min<index_t>(r, rem);
  return {b, b + base + (r < rem ? 1 : 0)};
}

class Collective {
 public:
  virtual ~Collective() = default;
  virtual int rank() const = 0;
  virtual int size() const = 0;
  /// all [sum(counts) * cols] = rows of every rank in rank order; local holds counts[rank()] * cols values.
  virtual void allgather_rows(const float* local, float* all, const std::vector<index_t>& counts, index_t cols) = 0;
  virtual void allgather_rows(const double* local, double* all, const std::vector<index_t>& counts, index_t cols) = 0;
  /// In place: data = sum over ranks.
  virtual void allreduce_sum(float* data, std::size_t n) = 0;
  virtual void allreduce_sum(double* data, std::size_t n) = 0;
  /// In place: data = rank root's data.
  virtual void broadcast(float* data, std::size_t n, int root) = 0;
  virtual void broadcast(double* data, std::size_t n, int root) = 0;
  /// In place: s = rank root's string (error messages every rank reports).
  virtual void broadcast(std::string& s, int root) = 0;
  /// Every rank's value, in rank order.
  virtual std::vector<std::uint64_t> allgather(std::uint64_t v) = 0;
  /// Seconds spent inside collective calls so far (for the communication share in benchmarks).
  virtual double seconds() const { return 0; }
};

/// One process: rank 0 of 1.
class LocalCollective final : public Collective {
 public:
  int rank() const override { return 0; }
  int size() const override { return 1; }
  void allgather_rows(const float* l, float* a, const std::vector<index_t>& c, index_t cols) override { copy(l, a, c, cols); }
  void allgather_rows(const double* l, double* a, const std::vector<index_t>& c, index_t cols) override { copy(l, a, c, cols); }
  void allreduce_sum(float*, std::size_t) override {}
  void allreduce_sum(double*, std::size_t) override {}
  void broadcast(float*, std::size_t, int) override {}
  void broadcast(double*, std::size_t, int) override {}
  void broadcast(std::string&, int) override {}
  std::vector<std::uint64_t> allgather(std::uint64_t v) override { return {v}; }

 private:
  template <class T>
  static void copy(const T* l, T* a, const std::vector<index_t>& c, index_t cols) {
    MSSPLACE_CHECK(c.size() == 1, ValueError, "LocalCollective: ", c.size(), " counts for one rank");
    if (l != a) std::copy_n(l, c[0] * cols, a);
  }
};

/// FNV-1a of a run's description (its configuration and data rows): what check_ranks_agree compares.
inline std::uint64_t run_hash_of(std::string_view s) {
  std::uint64_t h = 1469598103934665603ULL;
  for (unsigned char ch : s) h = (h ^ ch) * 1099511628211ULL;
  return h;
}

/// Stops every rank, before any step, when the ranks' hashes of their configuration and data differ.
inline void check_ranks_agree(Collective& c, std::uint64_t hash) {
  const auto h = c.allgather(hash);
  for (std::size_t r = 1; r < h.size(); ++r)
    MSSPLACE_CHECK(h[r] == h[0], ValueError, "rank ", r, " of ", h.size(),
                   " was started with a different configuration or data than rank 0 (hash ", h[r], " vs ", h[0],
                   "); start every rank with the same arguments and dataset");
}

inline Collective& local_collective() {
  static LocalCollective c;
  return c;
}

}  // namespace mssplace
