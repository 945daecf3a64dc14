// The doctest main of the portable test executables (tests/CMakeLists.txt: built
// without -march, run once per instruction-set path with MSSPLACE_ISA set). A path
// this CPU cannot execute exits 77, which ctest reports as skipped.
#define DOCTEST_CONFIG_IMPLEMENT
#include <doctest/doctest.h>

#include <cstdio>
#include <cstdlib>
#include <mssplace/core/isa.hpp>

int main(int argc, char** argv) {
  if (const char* want = std::getenv("MSSPLACE_ISA")) {
    const auto isa = mssplace::parse_isa(want);
    if (!isa) {
      std::fprintf(stderr, "MSSPLACE_ISA=%s: not one of avx512, avx2, generic\n", want);
      return 2;
    }
    if (*isa > mssplace::cpu_isa()) {
      std::printf("skipped: this CPU cannot run the %s path (best: %s)\n", want,
                  mssplace::isa_name(mssplace::cpu_isa()));
      return 77;
    }
  }
  std::printf("instruction-set path: %s\n", mssplace::isa_summary().c_str());
  doctest::Context ctx(argc, argv);
  return ctx.run();
}
