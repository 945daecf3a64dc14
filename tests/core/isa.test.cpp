#include <doctest/doctest.h>

#include <cstdlib>
#include <optional>
#include <mssplace/core/dispatch.hpp>
#include <mssplace/core/isa.hpp>
#include <string>
#include <vector>

using namespace mssplace;

namespace {
// Restores the path chosen at start-up when a test case ends.
struct RestoreIsa {
  Isa saved = active_isa();
  ~RestoreIsa() { set_isa(saved); }
};
struct Env {  // sets MSSPLACE_ISA for one scope
  explicit Env(const char* v) { ::setenv("MSSPLACE_ISA", v, 1); }
  ~Env() {
    if (old)
      ::setenv("MSSPLACE_ISA", old->c_str(), 1);
    else
      ::unsetenv("MSSPLACE_ISA");
  }
  std::optional<std::string> old = std::getenv("MSSPLACE_ISA") ? std::optional<std::string>(std::getenv("MSSPLACE_ISA"))
                                                                 : std::nullopt;
};
}  // namespace

TEST_SUITE("core") {
  TEST_CASE("isa names round-trip and unknown names are refused") {
    for (Isa i : {Isa::generic, Isa::avx2, Isa::avx512}) CHECK(parse_isa(isa_name(i)) == i);
    CHECK_FALSE(parse_isa("sse4").has_value());
    CHECK_FALSE(parse_isa("").has_value());
    CHECK(Isa::generic < Isa::avx2);
    CHECK(Isa::avx2 < Isa::avx512);
    MESSAGE("path: ", isa_summary());
    CHECK(active_isa() <= cpu_isa());
    CHECK(compiled_isa() <= cpu_isa());  // this binary runs here, so the CPU has what it was compiled for
  }

  TEST_CASE("MSSPLACE_ISA picks a path no better than the CPU's and says why it did not") {
    std::string note;
    {
      Env e("generic");
      CHECK(detail::choose_isa(note) == Isa::generic);
      CHECK(note.empty());
    }
    {
      Env e("sse9");
      note.clear();
      CHECK(detail::choose_isa(note) == cpu_isa());
      CHECK(note.find("not one of avx512, avx2, generic") != std::string::npos);
    }
    if (cpu_isa() < Isa::avx512) {
      Env e("avx512");
      note.clear();
      CHECK(detail::choose_isa(note) == cpu_isa());
      CHECK(note.find("more than this CPU has") != std::string::npos);
    } else {
      Env e("avx2");
      note.clear();
      CHECK(detail::choose_isa(note) == Isa::avx2);
      CHECK(note.empty());
    }
  }

  TEST_CASE("set_isa switches the path and refuses one the CPU lacks") {
    RestoreIsa restore;
    set_isa(Isa::generic);
    CHECK(active_isa() == Isa::generic);
    set_isa(cpu_isa());
    CHECK(active_isa() == cpu_isa());
    if (cpu_isa() < Isa::avx512) CHECK_THROWS_AS(set_isa(Isa::avx512), ValueError);
  }

  TEST_CASE("dispatch runs the same loop on every path the CPU has, returning its value") {
    RestoreIsa restore;
    std::vector<float> x(1000), y(1000);
    for (int i = 0; i < 1000; ++i) x[i] = float(i) * 0.25f - 100.0f;
    std::vector<std::vector<float>> results;
    for (Isa i : {Isa::generic, Isa::avx2, Isa::avx512}) {
      if (i > cpu_isa()) continue;
      set_isa(i);
      const int positives = dispatch([&] {
        int n = 0;
        for (int k = 0; k < 1000; ++k) y[k] = x[k] > 0 ? x[k] * 2.0f : 0.0f, n += x[k] > 0;
        return n;
      });
      CHECK(positives == 599);
      results.push_back(y);
    }
    for (const auto& r : results) CHECK(r == results.front());  // exact: no rounding in this loop
  }

  TEST_CASE("parallel_for_isa and parallel_chunks_isa cover the range once") {
    std::vector<int> hits(10007, 0);
    parallel_for_isa(0, 10007, [&](std::int64_t i) { hits[i] += 1; });
    for (int h : hits) REQUIRE(h == 1);
    std::vector<std::int64_t> sums(64, 0);
    const int nt = parallel_chunks_isa(10007, [&](int t, std::int64_t lo, std::int64_t hi) {
      for (std::int64_t i = lo; i < hi; ++i) sums[t] += i;
    });
    std::int64_t total = 0;
    for (int t = 0; t < nt; ++t) total += sums[t];
    CHECK(total == 10006LL * 10007 / 2);
  }
}
