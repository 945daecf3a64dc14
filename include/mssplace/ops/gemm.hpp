#pragma once
// Deprecated forwarding header (kept for one release): the GEMM moved to
// kernels/gemm.hpp as mssplace::kernels::gemm (issue 15). Include that instead.
#include "mssplace/kernels/gemm.hpp"

namespace mssplace::ops::detail {
using kernels::gemm;
using kernels::gemm_eigen;
using kernels::gemm_kernel;
using kernels::GemmKernel;
using kernels::use_avx512_sgemm;
}  // namespace mssplace::ops::detail
