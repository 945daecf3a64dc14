#include <doctest/doctest.h>

#include <mssplace/kernels/strided.hpp>
#include <cmath>
#include <vector>

#include "support/testing.hpp"

using namespace mssplace;
using kernels::strided::gather_phases;
using kernels::strided::overlap_add;
using kernels::strided::scatter_phases;

namespace {
// Distinct values with both signs and some -0.0, so a moved or rounded value shows.
std::vector<float> values(index_t n, std::uint64_t seed) {
  const Tensor<float> t = testing::random_tensor_f({n}, seed, -3, 3);
  std::vector<float> v(t.data(), t.data() + n);
  for (index_t i = 0; i < n; i += 7) v[static_cast<std::size_t>(i)] = -0.0f;
  return v;
}
// The block widths this CPU runs: 0 (plain loops), 8 (avx2), 16 (avx512).
std::vector<int> widths() {
  std::vector<int> w{0};
  if (cpu_isa() >= Isa::avx2) w.push_back(8);
  if (cpu_isa() >= Isa::avx512) w.push_back(16);
  return w;
}
bool same_bits(float a, float b) { return std::signbit(a) == std::signbit(b) && (a == b || (a != a && b != b)); }

template <int S, int K>
void check_gather(int lanes) {
  for (index_t n : {1, 7, 8, 15, 16, 17, 31, 33, 40}) {
    for (index_t slack : {0, 1, 2, 5, 70}) {  // how far src may be read past the last tile's K values
      for (index_t room : {n, n + 15}) {      // how far dst may be written past n
        const index_t len = S * (n - 1) + K + slack;
        const auto src = values(len, 3 + n);
        std::vector<std::vector<float>> d(K, std::vector<float>(static_cast<std::size_t>(room), 99.0f));
        float* dst[K];
        for (int k = 0; k < K; ++k) dst[k] = d[static_cast<std::size_t>(k)].data();
        gather_phases<S, K>(src.data(), len, n, dst, room, lanes);
        for (int k = 0; k < K; ++k)
          for (index_t j = 0; j < n; ++j) {
            CAPTURE(n);
            CAPTURE(slack);
            CAPTURE(room);
            CAPTURE(k);
            CAPTURE(j);
            REQUIRE(same_bits(dst[k][j], src[static_cast<std::size_t>(S * j + k)]));
          }
      }
    }
  }
}

template <int S, bool Add>
void check_scatter(int lanes) {
  for (index_t n : {1, 7, 8, 16, 17, 33, 40}) {
    for (index_t cut : {0, 1, S - 1}) {  // the destination ends inside the last tile
      const index_t len = S * n - cut;
      std::vector<std::vector<float>> s;
      const float* src[S];
      for (int k = 0; k < S; ++k) s.push_back(values(n, 50 + 10 * n + k));
      for (int k = 0; k < S; ++k) src[k] = s[static_cast<std::size_t>(k)].data();
      const float add = 0.25f;
      std::vector<float> dst = values(len + 3, 7), ref = dst;
      scatter_phases<S, Add>(src, n, add, dst.data(), len, lanes);
      for (index_t j = 0; j < n; ++j)
        for (int k = 0; k < S && S * j + k < len; ++k) {
          float& r = ref[static_cast<std::size_t>(S * j + k)];
          r = Add ? r + (src[k][j] + add) : src[k][j] + add;
        }
      for (std::size_t i = 0; i < dst.size(); ++i) {  // past len: untouched
        CAPTURE(n);
        CAPTURE(cut);
        CAPTURE(i);
        REQUIRE(same_bits(dst[i], ref[i]));
      }
    }
  }
}
template <int S>
void check_overlap(int lanes) {
  constexpr int A = S + 2;
  for (index_t n : {1, 3, 7, 8, 9, 16, 17, 20, 33, 40}) {
    const index_t len = S * n + 2;
    std::vector<std::vector<float>> s;
    const float* src[A];
    for (int b = 0; b < A; ++b) s.push_back(values(n + 16, 90 + 10 * n + b));
    for (int b = 0; b < A; ++b) src[b] = s[static_cast<std::size_t>(b)].data();
    std::vector<float> dst(static_cast<std::size_t>(len + 4), 7.0f), ref = dst;
    overlap_add<S, A>(src, n, dst.data(), len, lanes);
    std::fill(ref.begin(), ref.begin() + len, 0.0f);
    for (int b = 0; b < A; ++b)
      for (index_t j = 0; j < n; ++j) ref[static_cast<std::size_t>(S * j + b)] += src[b][j];
    for (std::size_t i = 0; i < dst.size(); ++i) {
      CAPTURE(n);
      CAPTURE(i);
      REQUIRE(same_bits(dst[i], ref[i]));
    }
  }
}
}  // namespace

TEST_SUITE("kernels") {
  TEST_CASE("strided overlap_add is bit for bit the zero fill and the two scalar passes") {
    for (int lanes : widths()) {
      CAPTURE(lanes);
      check_overlap<2>(lanes);
      check_overlap<4>(lanes);
    }
  }
  // lanes 16 and 8 are the shuffle blocks of the avx512 and avx2 paths (functions with those
  // target attributes, in every x86-64 build), 0 the plain loop; each width where the CPU runs it.
  TEST_CASE("strided gather_phases moves exactly src[S j + k] at every block width") {
    for (int lanes : widths()) {
      CAPTURE(lanes);
      check_gather<2, 1>(lanes);  // one phase (im2col at stride 2)
      check_gather<2, 2>(lanes);
      check_gather<2, 4>(lanes);
      check_gather<4, 1>(lanes);
      check_gather<4, 4>(lanes);
      check_gather<4, 6>(lanes);
    }
  }
  TEST_CASE("strided scatter_phases writes or adds src[k][j] + add at S j + k and nothing past the end") {
    for (int lanes : widths()) {
      CAPTURE(lanes);
      check_scatter<2, false>(lanes);
      check_scatter<2, true>(lanes);
      check_scatter<4, false>(lanes);
      check_scatter<4, true>(lanes);
    }
  }
}
