#pragma once
// dispatch(f): runs the callable f compiled for the active instruction set
// (core/isa.hpp). f's body, and everything it calls that can be inlined, is
// compiled once per path: the wrappers below carry the target attribute and
// `flatten`, so a loop written once in portable C++ is vectorised with AVX-512
// or AVX2 + FMA in a build without -march. Where the active path is the one the
// translation unit was compiled for (a -march=native build), f runs as compiled.
//
// Granularity: call dispatch once per piece of work worth microseconds (a row, a
// tile block, a thread's chunk), never per element. OpenMP regions must stay
// outside f (GCC outlines `#pragma omp` bodies into functions of their own,
// which the wrapper's attributes do not reach): parallel_for_isa and
// parallel_chunks_isa below put the dispatch inside each thread's chunk. Calls that f makes to functions
// marked noinline (kernels::gemm, which dispatches itself) stay calls.
#include <cstdint>
#include <utility>

#include "mssplace/core/parallel.hpp"
#include "mssplace/core/isa.hpp"

namespace mssplace {

namespace detail {
#if MSSPLACE_X86_DISPATCH
template <class F>
[[gnu::flatten]] MSSPLACE_TARGET_AVX512 inline decltype(auto) run_avx512(F& f) {
  return f();
}
template <class F>
[[gnu::flatten]] MSSPLACE_TARGET_AVX2 inline decltype(auto) run_avx2(F& f) {
  return f();
}
#endif
}  // namespace detail

/// f() compiled for active_isa() (see the file comment).
template <class F>
decltype(auto) dispatch(F&& f) {
#if MSSPLACE_X86_DISPATCH && defined(__OPTIMIZE__)
  // Only paths above the compiled one need a wrapper: below it the compiler's
  // own flags already allow more, and a target attribute cannot take ISA away.
  constexpr Isa built = compiled_isa();
  const Isa isa = active_isa();
  if constexpr (built < Isa::avx512)
    if (isa == Isa::avx512) return detail::run_avx512(f);
  if constexpr (built < Isa::avx2)
    if (isa == Isa::avx2) return detail::run_avx2(f);
#endif
  return f();
}

/// parallel_for over [begin, end) whose iterations run dispatched; each thread
/// dispatches once per contiguous chunk of iterations (static split, as
/// parallel_for's schedule(static)), so f(i) may be cheap.
template <class F>
void parallel_for_isa(std::int64_t begin, std::int64_t end, F&& f, std::int64_t min_parallel = 2) {
  const std::int64_t n = end - begin;
  if (n <= 0) return;
  const std::int64_t per_thread = n >= min_parallel ? 1 : n;
  parallel_chunks(
      n,
      [&](int, std::int64_t lo, std::int64_t hi) {
        dispatch([&] {
          for (std::int64_t i = begin + lo; i < begin + hi; ++i) f(i);
        });
      },
      per_thread);
}

/// parallel_chunks whose chunks run dispatched: f(tid, lo, hi) compiled for the
/// active path (same split and return value as parallel_chunks).
template <class F>
int parallel_chunks_isa(std::int64_t n, F&& f, std::int64_t min_per_thread = 1) {
  return parallel_chunks(
      n, [&](int t, std::int64_t lo, std::int64_t hi) { dispatch([&] { f(t, lo, hi); }); }, min_per_thread);
}

}  // namespace mssplace
