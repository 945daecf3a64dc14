#pragma once
// OpenBLAS's kernel set on AVX-512 CPUs its build does not know.
// OpenBLAS with DYNAMIC_ARCH (Debian's) picks its kernels once, when it loads:
// from OPENBLAS_CORETYPE if set, else from the CPU model. Debian 12's 0.3.21
// falls back to its AVX2 (Haswell) kernels on CPUs newer than its tables, AVX-512
// ones included: on an AMD EPYC Zen 5 (family 0x1A) its SkylakeX kernels run
// SGEMM 1024 at 358 GFLOP/s against Haswell's 194 (2 threads, bench_ops), and
// PyTorch's oneDNN convolutions already use AVX-512 there.
//
// prefer_avx512_blas(argv), called first thing in main, fixes that for one
// program: where the CPU has AVX-512 F/BW/DQ/VL, OpenBLAS chose Haswell or Zen
// and OPENBLAS_CORETYPE is unset, it sets OPENBLAS_CORETYPE=SkylakeX and
// re-executes the program (once: the variable is then set). Setting
// OPENBLAS_CORETYPE yourself (e.g. =Haswell) keeps your choice. The library
// itself never does this behind a caller's back: only our executables call it.
#include <cstdlib>
#include <cstring>

#ifdef MSSPLACE_HAS_BLAS
#include <cblas.h>
#if defined(__linux__) && defined(__x86_64__)
#include <unistd.h>
#define MSSPLACE_BLAS_REEXEC 1
#endif
#endif

namespace mssplace::ops {

/// The kernel set OpenBLAS runs ("SkylakeX", "Haswell", ...), or "eigen" without OpenBLAS.
inline const char* blas_kernels() {
#ifdef MSSPLACE_HAS_BLAS
  return openblas_get_corename();
#else
  return "eigen";
#endif
}

/// True where the kernel set OpenBLAS loaded uses AVX-512 (false without OpenBLAS).
/// The one place that knows the names: ops/gemm.hpp asks it too.
inline bool blas_has_avx512_kernels() {
#ifdef MSSPLACE_HAS_BLAS
  const char* c = openblas_get_corename();
  return c && (std::strcmp(c, "SkylakeX") == 0 || std::strcmp(c, "Cooperlake") == 0 ||
               std::strcmp(c, "SapphireRapids") == 0);
#else
  return false;
#endif
}

/// True where OpenBLAS runs AVX2 kernels on a CPU with the AVX-512 subsets its
/// SkylakeX kernels need, and the user has not chosen a kernel set.
inline bool avx512_blas_would_help() {
#ifdef MSSPLACE_BLAS_REEXEC
  if (std::getenv("OPENBLAS_CORETYPE") || blas_has_avx512_kernels()) return false;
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

}  // namespace mssplace::ops
