#pragma once
// Deprecated forwarding header (kept for one release): the OpenBLAS kernel-set
// queries moved to kernels/blas.hpp (mssplace::kernels). prefer_avx512_blas, which
// re-executes the process, left the library for app/mssplace_app/platform/blas_reexec.hpp
// (mssplace::apps::prefer_avx512_blas): a library header never restarts its host.
#include "mssplace/kernels/blas.hpp"

namespace mssplace::ops {
using kernels::blas_has_avx512_kernels;
using kernels::blas_kernels;
}  // namespace mssplace::ops
