// `mssplace --version`: the library version, the instruction-set path that runs
// (core/isa.hpp) and OpenBLAS's kernel set; MSSPLACE_ISA forces the path and an
// unknown value is reported, not obeyed.
#include <doctest/doctest.h>

#include <mssplace/core/isa.hpp>
#include <mssplace/version.hpp>
#include <string>

#include "apps/cli_run.hpp"

using namespace apps_testing;

TEST_SUITE("apps") {
  TEST_CASE("--version names the version, the instruction-set path and the BLAS kernels") {
    const Run r = cli("--version");
    CHECK(r.rc == 0);
    CHECK(r.log.find(std::string("mssplace ") + mssplace::version) != std::string::npos);
    CHECK(r.log.find(std::string("instruction set: ") + mssplace::isa_name(mssplace::cpu_isa()) + " (cpu") !=
          std::string::npos);
    CHECK(r.log.find("blas kernels: ") != std::string::npos);

    const Run g = cli_env("MSSPLACE_ISA=generic", "--version");
    CHECK(g.rc == 0);
    CHECK(g.log.find("instruction set: generic (cpu") != std::string::npos);

    const Run bad = cli_env("MSSPLACE_ISA=sse9", "--version");
    CHECK(bad.rc == 0);
    CHECK(bad.log.find("MSSPLACE_ISA=sse9 is not one of avx512, avx2, generic") != std::string::npos);
  }
}
