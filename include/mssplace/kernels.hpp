#pragma once
// Kernels: the numeric kernels without a tape that ops, sparse and eval share
// (GEMM dispatch, the AVX-512 SGEMM, the Winograd transforms, the OpenBLAS kernel set).
#include "mssplace/kernels/blas.hpp"
#include "mssplace/kernels/gemm.hpp"
#include "mssplace/kernels/sgemm_avx512.hpp"
#include "mssplace/kernels/winograd.hpp"
