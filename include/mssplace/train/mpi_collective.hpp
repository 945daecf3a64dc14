#pragma once
// MpiCollective: the Collective of a data-parallel run over MPI (Open MPI),
// compiled only when MSSPLACE_HAS_MPI is defined (CMake option
// MSSPLACE_WITH_MPI links MPI::MPI_CXX and defines it); without it this header
// is empty. MpiSession owns MPI_Init/MPI_Finalize for a program. Every call is
// a plain MPI collective on MPI_COMM_WORLD with the default error handler
// (MPI_ERRORS_ARE_FATAL): a failed collective ends the whole job, it never hangs.
#ifdef MSSPLACE_HAS_MPI
#include <mpi.h>

#include <chrono>
#include <cstdlib>
#include <limits>

#include "mssplace/train/collective.hpp"

namespace mssplace {

class MpiSession {
 public:
  MpiSession(int* argc, char*** argv) {
    int init = 0;
    MPI_Initialized(&init);
    if (!init) {
      MPI_Init(argc, argv);
      owner_ = true;
    }
  }
  ~MpiSession() {
    int fin = 0;
    MPI_Finalized(&fin);
    if (owner_ && !fin) MPI_Finalize();
  }
  MpiSession(const MpiSession&) = delete;
  MpiSession& operator=(const MpiSession&) = delete;

 private:
  bool owner_ = false;
};

class MpiCollective final : public Collective {
 public:
  explicit MpiCollective(MPI_Comm comm = MPI_COMM_WORLD) : comm_(comm) {
    MPI_Comm_rank(comm_, &rank_);
    MPI_Comm_size(comm_, &size_);
  }
  int rank() const override { return rank_; }
  int size() const override { return size_; }
  void allgather_rows(const float* l, float* a, const std::vector<index_t>& c, index_t cols) override {
    gather(l, a, c, cols, MPI_FLOAT);
  }
  void allgather_rows(const double* l, double* a, const std::vector<index_t>& c, index_t cols) override {
    gather(l, a, c, cols, MPI_DOUBLE);
  }
  void allreduce_sum(float* d, std::size_t n) override { timed([&] { MPI_Allreduce(MPI_IN_PLACE, d, to_int(n), MPI_FLOAT, MPI_SUM, comm_); }); }
  void allreduce_sum(double* d, std::size_t n) override { timed([&] { MPI_Allreduce(MPI_IN_PLACE, d, to_int(n), MPI_DOUBLE, MPI_SUM, comm_); }); }
  void broadcast(float* d, std::size_t n, int root) override { timed([&] { MPI_Bcast(d, to_int(n), MPI_FLOAT, root, comm_); }); }
  void broadcast(double* d, std::size_t n, int root) override { timed([&] { MPI_Bcast(d, to_int(n), MPI_DOUBLE, root, comm_); }); }
  void broadcast(std::string& s, int root) override {
    timed([&] {
      unsigned long long n = s.size();
      MPI_Bcast(&n, 1, MPI_UNSIGNED_LONG_LONG, root, comm_);
      s.resize(static_cast<std::size_t>(n));
      if (n) MPI_Bcast(s.data(), to_int(n), MPI_CHAR, root, comm_);
    });
  }
  std::vector<std::uint64_t> allgather(std::uint64_t v) override {
    std::vector<unsigned long long> out(static_cast<std::size_t>(size_));
    unsigned long long x = v;
    timed([&] { MPI_Allgather(&x, 1, MPI_UNSIGNED_LONG_LONG, out.data(), 1, MPI_UNSIGNED_LONG_LONG, comm_); });
    return {out.begin(), out.end()};
  }
  double seconds() const override { return seconds_; }
  /// Ends every rank of the job (after the caller printed why): what a rank does on an error, so no rank waits forever.
  [[noreturn]] void abort(int code) const {
    MPI_Abort(comm_, code);
    std::abort();
  }

 private:
  static int to_int(std::size_t n) {
    MSSPLACE_CHECK(n <= static_cast<std::size_t>(std::numeric_limits<int>::max()), ValueError, "MpiCollective: ", n,
                   " elements in one call (more than MPI's int count)");
    return static_cast<int>(n);
  }
  template <class T>
  void gather(const T* l, T* a, const std::vector<index_t>& c, index_t cols, MPI_Datatype type) {
    MSSPLACE_CHECK(static_cast<int>(c.size()) == size_, ValueError, "MpiCollective: ", c.size(), " counts for ", size_, " ranks");
    std::vector<int> counts, displs;
    std::size_t off = 0;
    for (index_t n : c) {
      counts.push_back(to_int(static_cast<std::size_t>(n * cols)));
      displs.push_back(to_int(off));
      off += static_cast<std::size_t>(n * cols);
    }
    timed([&] { MPI_Allgatherv(l, counts[static_cast<std::size_t>(rank_)], type, a, counts.data(), displs.data(), type, comm_); });
  }
  template <class F>
  void timed(F&& f) {
    const auto t0 = std::chrono::steady_clock::now();
    f();
    seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  MPI_Comm comm_;
  int rank_ = 0, size_ = 1;
  double seconds_ = 0;
};

}  // namespace mssplace
#endif
