#pragma once
// For programs only (the CLI, benchmarks, examples), never for the library: a
// library must not restart its host. prefer_avx512_blas(argv), called first
// thing in main, gives the program OpenBLAS's AVX-512 kernels where the CPU has
// AVX-512 F/BW/DQ/VL, OpenBLAS chose AVX2 ones (Haswell, Zen: its CPU table does
// not know the CPU, kernels/blas.hpp) and OPENBLAS_CORETYPE is unset: it sets
// OPENBLAS_CORETYPE=SkylakeX and re-executes the program once (the variable is
// then set). OpenBLAS reads the variable only when it loads, so a running
// process cannot switch. Setting OPENBLAS_CORETYPE yourself (e.g. =Haswell) keeps
// your choice. Moved here from ops/blas_kernels.hpp (issue 15).
#include <cstdlib>

#include "mssplace/kernels/blas.hpp"

#if defined(MSSPLACE_HAS_BLAS) && defined(__linux__) && defined(__x86_64__)
#include <unistd.h>
#define MSSPLACE_BLAS_REEXEC 1
#endif

namespace mssplace::apps {

/// True where OpenBLAS runs AVX2 kernels on a CPU with the AVX-512 subsets its
/// SkylakeX kernels need, and the user has not chosen a kernel set.
inline bool avx512_blas_would_help() {
#ifdef MSSPLACE_BLAS_REEXEC
  if (std::getenv("OPENBLAS_CORETYPE") || kernels::blas_has_avx512_kernels()) return false;
  __builtin_cpu_init();
  return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
         __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512vl");
#else
  return false;
#endif
}

/// See the file comment. Returns (without re-executing) when nothing is to be
/// done or the re-execution fails; argv is main's (null-terminated).
inline void prefer_avx512_blas(char** argv) {
#ifdef MSSPLACE_BLAS_REEXEC
  if (!argv || !avx512_blas_would_help()) return;
  if (setenv("OPENBLAS_CORETYPE", "SkylakeX", 1) != 0) return;
  execv("/proc/self/exe", argv);
  unsetenv("OPENBLAS_CORETYPE");  // exec failed: go on with the kernels already loaded
#else
  (void)argv;
#endif
}

}  // namespace mssplace::apps
