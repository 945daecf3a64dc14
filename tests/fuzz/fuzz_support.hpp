#pragma once
// Shared by the libFuzzer harnesses (tests/fuzz/fuzz_*.cpp, docs/reliability.md).
// A parser may reject its input with an mssplace::Error (IoError, ValueError,
// ShapeError): that is the documented behaviour. Anything else - a crash, a
// sanitizer report, another exception type escaping, a broken invariant - is a bug.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include <mssplace/core/error.hpp>

namespace fuzz {

/// Runs f; the documented rejection (mssplace::Error) is swallowed, everything else escapes.
template <class F>
bool accepted(F&& f) {
  try {
    f();
    return true;
  } catch (const mssplace::Error&) {
    return false;
  }
}

inline std::string bytes(const std::uint8_t* data, std::size_t size) {
  return std::string(reinterpret_cast<const char*>(data), size);
}

}  // namespace fuzz

#define FUZZ_ASSERT(cond)                                                                       \
  do {                                                                                          \
    if (!(cond)) {                                                                              \
      std::fprintf(stderr, "fuzz invariant failed: %s (%s:%d)\n", #cond, __FILE__, __LINE__); \
      std::abort();                                                                             \
    }                                                                                           \
  } while (0)
