#pragma once
// main() of every benchmark binary: Google Benchmark's BENCHMARK_MAIN plus the
// OpenBLAS kernel choice of app/mssplace_app/platform/blas_reexec.hpp (recorded in the context
// as blas_kernels, so JSON results say which GEMM kernels ran) and the instruction-set
// path of core/isa.hpp (as isa: MSSPLACE_ISA, else the CPU's best).
#include <benchmark/benchmark.h>

#include <mssplace/core/isa.hpp>
#include <mssplace/kernels/blas.hpp>

#include "mssplace_app/platform/blas_reexec.hpp"

#define MSSPLACE_BENCHMARK_MAIN()                                             \
  int main(int argc, char** argv) {                                           \
    mssplace::apps::prefer_avx512_blas(argv);                                 \
    benchmark::AddCustomContext("blas_kernels", mssplace::kernels::blas_kernels()); \
    benchmark::AddCustomContext("isa", mssplace::isa_summary());             \
    benchmark::Initialize(&argc, argv);                                       \
    if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;         \
    benchmark::RunSpecifiedBenchmarks();                                      \
    benchmark::Shutdown();                                                    \
    return 0;                                                                 \
  }                                                                           \
  static_assert(true, "")
