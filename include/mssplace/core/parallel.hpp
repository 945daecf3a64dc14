#pragma once
// The one thread pool: OpenMP (libgomp). Kernels split work with parallel_for;
// Eigen's GEMM parallelises itself with the same OpenMP runtime when called
// outside a parallel region and stays single-threaded inside one, so there is
// never a second pool competing for the two cores (pytorch-baseline.md §7).
#include <algorithm>
#include <cstdint>

#if defined(MSSPLACE_HAS_OPENMP) || defined(_OPENMP)
#include <omp.h>
#define MSSPLACE_OMP 1
#endif

namespace mssplace {

inline int num_threads() {
#ifdef MSSPLACE_OMP
  return omp_get_max_threads();
#else
  return 1;
#endif
}
inline void set_num_threads(int n) {
#ifdef MSSPLACE_OMP
  omp_set_num_threads(std::max(1, n));
#else
  (void)n;
#endif
}
inline bool in_parallel() {
#ifdef MSSPLACE_OMP
  return omp_in_parallel() != 0;
#else
  return false;
#endif
}

/// Runs f(i) for i in [begin, end). Runs serially when the range has fewer
/// than min_parallel iterations (small ops are faster on one thread) or when
/// already inside a parallel region. Static schedule: deterministic split.
template <class F>
void parallel_for(std::int64_t begin, std::int64_t end, F&& f, std::int64_t min_parallel = 2) {
  const std::int64_t n = end - begin;
  if (n <= 0) return;
#ifdef MSSPLACE_OMP
  if (n >= min_parallel && !in_parallel() && num_threads() > 1) {
#pragma omp parallel for schedule(static)
    for (std::int64_t i = begin; i < end; ++i) f(i);
    return;
  }
#else
  (void)min_parallel;
#endif
  for (std::int64_t i = begin; i < end; ++i) f(i);
}

/// Splits [0, n) into one contiguous chunk per thread and runs f(tid, lo, hi).
/// Use for reductions: each thread accumulates privately, then combine in tid
/// order, so results do not depend on scheduling.
template <class F>
int parallel_chunks(std::int64_t n, F&& f, std::int64_t min_per_thread = 1) {
  int nt = 1;
#ifdef MSSPLACE_OMP
  if (!in_parallel()) nt = static_cast<int>(std::min<std::int64_t>(num_threads(), std::max<std::int64_t>(1, n / std::max<std::int64_t>(1, min_per_thread))));
#else
  (void)min_per_thread;
#endif
  if (nt <= 1) {
    f(0, std::int64_t{0}, n);
    return 1;
  }
#ifdef MSSPLACE_OMP
#pragma omp parallel num_threads(nt)
  {
    const int t = omp_get_thread_num();
    const std::int64_t lo = n * t / nt, hi = n * (t + 1) / nt;
    f(t, lo, hi);
  }
#endif
  return nt;
}

}  // namespace mssplace
