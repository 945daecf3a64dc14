#pragma once
// Which kernel set OpenBLAS runs. OpenBLAS with DYNAMIC_ARCH (Debian's) picks its
// kernels once, when it loads: from OPENBLAS_CORETYPE if set, else from the CPU
// model. Debian 12's 0.3.21 falls back to its AVX2 (Haswell) kernels on CPUs newer
// than its tables, AVX-512 ones included: on an AMD EPYC Zen 5 (family 0x1A) its
// SkylakeX kernels run SGEMM 1024 at 358 GFLOP/s against Haswell's 194 (2 threads,
// bench_ops), and PyTorch's oneDNN convolutions already use AVX-512 there.
// kernels/gemm.hpp routes single-threaded float GEMMs to its own AVX-512 SGEMM
// where the loaded set is weaker. Choosing the set for a whole program
// (OPENBLAS_CORETYPE=SkylakeX) is the program's business, never the library's:
// app/mssplace_app/platform/blas_reexec.hpp does it for our executables.
#include <cstring>

#ifdef MSSPLACE_HAS_BLAS
#include <cblas.h>
#endif

namespace mssplace::kernels {

/// The kernel set OpenBLAS runs ("SkylakeX", "Haswell", ...), or "eigen" without OpenBLAS.
inline const char* blas_kernels() {
#ifdef MSSPLACE_HAS_BLAS
  return openblas_get_corename();
#else
  return "eigen";
#endif
}

/// True where the kernel set OpenBLAS loaded uses AVX-512 (false without OpenBLAS).
/// The one place that knows the names: kernels/gemm.hpp and app/mssplace_app/platform/blas_reexec.hpp ask it.
inline bool blas_has_avx512_kernels() {
#ifdef MSSPLACE_HAS_BLAS
  const char* c = openblas_get_corename();
  return c && (std::strcmp(c, "SkylakeX") == 0 || std::strcmp(c, "Cooperlake") == 0 ||
               std::strcmp(c, "SapphireRapids") == 0);
#else
  return false;
#endif
}

}  // namespace mssplace::kernels
