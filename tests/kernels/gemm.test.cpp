#include <doctest/doctest.h>

#include <mssplace/kernels/blas.hpp>
#include <mssplace/kernels/gemm.hpp>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "support/testing.hpp"

using namespace mssplace;
using kernels::GemmKernel;

namespace {
struct Case {
  bool ta, tb;
  index_t M, N, K;
};
// Register-tile edges (12 rows, 32 columns), 16-wide transpose edges, K-blocks
// of 384 (K = 900 has three), A blocks of 240 rows (M = 500, 600), one block of
// 264 rows where a whole pack has two (M = 256: gemm_packed below compares the
// bits), all four transposes, and the Winograd conv's shapes.
const std::vector<Case> cases{
    {false, false, 64, 256, 64}, {false, true, 64, 64, 256}, {true, false, 64, 256, 64},  {false, false, 37, 53, 401},
    {true, true, 29, 70, 33},    {false, true, 13, 17, 900}, {true, false, 5, 3, 2},      {false, false, 1, 1, 1},
    {true, true, 12, 32, 16},    {false, true, 25, 47, 17},  {true, false, 256, 33, 129}, {false, false, 500, 40, 70},
    {true, true, 600, 33, 20}};

struct Operands {
  index_t lda, ldb, ldc;
  std::vector<float> A, B, C;
};
// Leading dimensions wider than the rows, so that reads past a row and writes
// past C's N columns would show.
Operands operands(const Case& c, std::uint64_t seed) {
  Operands o;
  o.lda = c.ta ? c.M + 3 : c.K + 5;
  o.ldb = c.tb ? c.K + 2 : c.N + 7;
  o.ldc = c.N + 1;
  auto fill = [&](std::vector<float>& v, index_t n, std::uint64_t s) {
    const auto t = testing::random_tensor_f({n}, s);
    v.assign(t.data(), t.data() + n);
  };
  fill(o.A, (c.ta ? c.K : c.M) * o.lda, seed);
  fill(o.B, (c.tb ? c.N : c.K) * o.ldb, seed + 1);
  fill(o.C, c.M * o.ldc, seed + 2);
  return o;
}

// alpha op(A) op(B) + beta C in double; returns max |got - want| / (1 + |want|).
double check(const Case& c, const Operands& o, const std::vector<float>& got, float alpha, float beta) {
  double worst = 0;
  for (index_t i = 0; i < c.M; ++i) {
    for (index_t j = 0; j < c.N; ++j) {
      double acc = 0;
      for (index_t k = 0; k < c.K; ++k)
        acc += double(c.ta ? o.A[k * o.lda + i] : o.A[i * o.lda + k]) *
               double(c.tb ? o.B[j * o.ldb + k] : o.B[k * o.ldb + j]);
      const double want = alpha * acc + (beta == 0.0f ? 0.0 : beta * double(o.C[i * o.ldc + j]));
      worst = std::max(worst, std::abs(double(got[i * o.ldc + j]) - want) / (1 + std::abs(want)));
    }
    CHECK(got[i * o.ldc + c.N] == o.C[i * o.ldc + c.N]);  // the padding column is untouched
  }
  return worst;
}
}  // namespace

TEST_SUITE("kernels") {
  // Each of our kernels where this CPU runs it (core/isa.hpp: they are compiled
  // into every x86-64 build, with or without -march).
  template <class Sgemm>
  void check_kernel(const char* name, Isa needs, Sgemm sgemm) {
    if (cpu_isa() < needs) {
      MESSAGE("skipped ", name, ": this CPU has only ", isa_name(cpu_isa()));
      return;
    }
    std::uint64_t seed = 10;
    for (const Case& c : cases) {
      const Operands o = operands(c, seed += 3);
      for (float beta : {0.0f, 1.0f, -0.5f}) {
        CAPTURE(name);
        CAPTURE(c.ta);
        CAPTURE(c.tb);
        CAPTURE(c.M);
        CAPTURE(c.N);
        CAPTURE(c.K);
        CAPTURE(beta);
        std::vector<float> C = o.C;
        if (beta == 0.0f)  // beta = 0 must not read C: NaNs there stay out of the result
          for (index_t i = 0; i < c.M; ++i)
            for (index_t j = 0; j < c.N; ++j) C[i * o.ldc + j] = std::numeric_limits<float>::quiet_NaN();
        sgemm(c.ta, c.tb, c.M, c.N, c.K, 0.75f, o.A.data(), o.lda, o.B.data(), o.ldb, beta, C.data(), o.ldc);
        // float sums of up to 900 products of values in [-1, 1]
        CHECK(check(c, o, C, 0.75f, beta) < 2e-6 * double(c.K) + 1e-6);
      }
    }
  }

  TEST_CASE("AVX-512 SGEMM equals a double reference (transposes, edges, K-blocks, beta 0 / 1 / other)") {
#if MSSPLACE_X86_DISPATCH
    check_kernel("avx512", Isa::avx512, kernels::avx512::sgemm);
#else
    MESSAGE("skipped: not an x86-64 GCC/Clang build");
#endif
  }

  TEST_CASE("AVX2 SGEMM equals a double reference (transposes, edges, K-blocks, beta 0 / 1 / other)") {
#if MSSPLACE_X86_DISPATCH
    check_kernel("avx2", Isa::avx2, kernels::avx2::sgemm);
#else
    MESSAGE("skipped: not an x86-64 GCC/Clang build");
#endif
  }

  // A row-major B whose rows are 64-byte aligned and an odd number of lines apart is read in
  // place (kernels/sgemm_blocked.hpp); the products must be the packed path's, bit for bit.
  template <class Sgemm>
  void check_in_place(const char* name, Isa needs, Sgemm sgemm) {
    if (cpu_isa() < needs) {
      MESSAGE("skipped ", name, ": this CPU has only ", isa_name(cpu_isa()));
      return;
    }
    for (const Case& c : {Case{false, false, 64, 256, 64}, Case{true, false, 37, 70, 900}, Case{false, false, 13, 32, 5},
                          Case{true, false, 250, 100, 33}}) {
      CAPTURE(name);
      CAPTURE(c.M);
      CAPTURE(c.N);
      CAPTURE(c.K);
      Operands o = operands(c, 77);  // ldb = N + 7: packed
      const index_t ld = (c.N + 15) / 16 * 16 + ((c.N + 15) / 16 % 2 == 0 ? 16 : 0);  // 16 x odd
      REQUIRE(ld % 32 == 16);
      Tensor<float> Bin = Tensor<float>::empty(Shape{c.K * ld});  // pool storage: 64-byte aligned
      for (index_t k = 0; k < c.K; ++k)
        for (index_t j = 0; j < ld; ++j) Bin[k * ld + j] = j < c.N ? o.B[k * o.ldb + j] : 7.0f;
      for (float beta : {0.0f, 1.0f}) {
        CAPTURE(beta);
        std::vector<float> packed = o.C, in_place = o.C;
        sgemm(c.ta, c.tb, c.M, c.N, c.K, 0.75f, o.A.data(), o.lda, o.B.data(), o.ldb, beta, packed.data(), o.ldc);
        sgemm(c.ta, c.tb, c.M, c.N, c.K, 0.75f, o.A.data(), o.lda, Bin.data(), ld, beta, in_place.data(), o.ldc);
        CHECK(check(c, o, in_place, 0.75f, beta) < 2e-6 * double(c.K) + 1e-6);
        for (std::size_t i = 0; i < packed.size(); ++i) {
          CAPTURE(i);
          REQUIRE(std::memcmp(&packed[i], &in_place[i], sizeof(float)) == 0);
        }
      }
    }
  }
  TEST_CASE("SGEMM reads an aligned B with an odd line stride in place, with the packed path's bits") {
#if MSSPLACE_X86_DISPATCH
    check_in_place("avx512", Isa::avx512, kernels::avx512::sgemm);
    check_in_place("avx2", Isa::avx2, kernels::avx2::sgemm);
#else
    MESSAGE("skipped: not an x86-64 GCC/Clang build");
#endif
  }

  TEST_CASE("gemm dispatch: the library kernel and our kernels agree inside a parallel region") {
    struct Restore {
      ~Restore() { kernels::gemm_kernel() = GemmKernel::automatic; }
    } restore;
    MESSAGE("OpenBLAS kernels: ", std::string(kernels::blas_kernels()), "; path ", isa_summary(),
            "; AVX-512 SGEMM on automatic: ", kernels::use_avx512_sgemm());
    const Case c{false, true, 40, 70, 300};
    const Operands o = operands(c, 99);
    auto run = [&](GemmKernel k) {
      kernels::gemm_kernel() = k;
      std::vector<float> C = o.C;
      // rows split over the threads, so each call runs inside a parallel region as
      // the Winograd conv's do (or on one thread: the dispatch takes both)
      parallel_chunks(c.M, [&](int, std::int64_t lo, std::int64_t hi) {
        kernels::gemm<float>(c.ta, c.tb, hi - lo, c.N, c.K, 1.0f, o.A.data() + lo * o.lda, o.lda, o.B.data(),
                                 o.ldb, 1.0f, C.data() + lo * o.ldc, o.ldc);
      });
      return C;
    };
    const auto lib = run(GemmKernel::library);
    CHECK(check(c, o, lib, 1.0f, 1.0f) < 1e-4);
    CHECK(check(c, o, run(GemmKernel::avx512), 1.0f, 1.0f) < 1e-4);  // the library's where the CPU lacks it
    CHECK(check(c, o, run(GemmKernel::avx2), 1.0f, 1.0f) < 1e-4);
    CHECK(check(c, o, run(GemmKernel::automatic), 1.0f, 1.0f) < 1e-4);
  }

  TEST_CASE("gemm_packed: op(A) packed once gives gemm's bits, on every kernel, with several B") {
    struct Restore {
      int threads = num_threads();
      ~Restore() {
        kernels::gemm_kernel() = GemmKernel::automatic;
        set_num_threads(threads);
      }
    } restore;
    set_num_threads(1);  // one thread's view, as inside the Winograd conv's parallel region
    for (GemmKernel k : {GemmKernel::library, GemmKernel::avx512, GemmKernel::avx2}) {
      kernels::gemm_kernel() = k;
      std::uint64_t seed = 200;
      for (const Case& c : cases) {
        const Operands o = operands(c, seed += 5);
        const Operands o2 = operands(c, seed + 1000);  // a second B for the same packed A
        CAPTURE(int(k));
        CAPTURE(c.ta);
        CAPTURE(c.tb);
        CAPTURE(c.M);
        CAPTURE(c.N);
        CAPTURE(c.K);
        std::vector<float> want = o.C, got = o.C, want2 = o.C, got2 = o.C;
        {
          const kernels::PackedA pa = kernels::pack_a<float>(c.ta, c.M, c.K, o.A.data(), o.lda);
          CHECK(pa.kernel == (kernels::single_thread_sgemm()));
          kernels::gemm_packed<float>(pa, c.tb, c.N, 0.75f, o.B.data(), o.ldb, 0.5f, got.data(), o.ldc);
          kernels::gemm_packed<float>(pa, c.tb, c.N, 0.75f, o2.B.data(), o2.ldb, 0.0f, got2.data(), o.ldc);
          kernels::gemm<float>(c.ta, c.tb, c.M, c.N, c.K, 0.75f, o.A.data(), o.lda, o.B.data(), o.ldb, 0.5f,
                               want.data(), o.ldc);
          kernels::gemm<float>(c.ta, c.tb, c.M, c.N, c.K, 0.75f, o.A.data(), o.lda, o2.B.data(), o2.ldb, 0.0f,
                               want2.data(), o.ldc);
        }
        CHECK(got == want);
        CHECK(got2 == want2);
      }
    }
  }
}
