#pragma once
// Which instruction set the hot kernels run: chosen once, at the first kernel
// call, from what the CPU supports, so a build without -march (a distribution,
// a ROS package, a user's plain Release build) runs the best path the CPU has.
//   avx512   AVX-512 F, BW, DQ and VL (+ AVX2, FMA)
//   avx2     AVX2 + FMA
//   generic  whatever the translation unit was compiled for (SSE2 on x86-64)
// MSSPLACE_ISA=avx512|avx2|generic (environment) forces a path no better than
// the CPU's; set_isa() does the same from code (tests, benchmarks). Nothing here
// prints: isa_note() says why a requested path was not taken.
#include <atomic>
#include <cstdlib>
#include <optional>
#include <string>
#include <string_view>

#include "mssplace/core/error.hpp"

#if (defined(__GNUC__) || defined(__clang__)) && (defined(__x86_64__) || defined(__i386__))
#define MSSPLACE_X86_DISPATCH 1
#define MSSPLACE_TARGET_AVX512 __attribute__((target("avx512f,avx512bw,avx512dq,avx512vl,avx2,fma,bmi2")))
#define MSSPLACE_TARGET_AVX2 __attribute__((target("avx2,fma,bmi2")))
#else
#define MSSPLACE_X86_DISPATCH 0
#define MSSPLACE_TARGET_AVX512
#define MSSPLACE_TARGET_AVX2
#endif

namespace mssplace {

enum class Isa { generic = 0, avx2 = 1, avx512 = 2 };

inline const char* isa_name(Isa isa) {
  switch (isa) {
    case Isa::avx512: return "avx512";
    case Isa::avx2: return "avx2";
    default: return "generic";
  }
}

inline std::optional<Isa> parse_isa(std::string_view s) {
  if (s == "avx512") return Isa::avx512;
  if (s == "avx2") return Isa::avx2;
  if (s == "generic") return Isa::generic;
  return std::nullopt;
}

/// The best path this CPU can execute.
inline Isa cpu_isa() {
#if MSSPLACE_X86_DISPATCH
  static const Isa best = [] {
    __builtin_cpu_init();
    if (__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
        __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("fma"))
      return Isa::avx512;
    if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) return Isa::avx2;
    return Isa::generic;
  }();
  return best;
#else
  return Isa::generic;
#endif
}

/// The path the translation unit's own flags already give (-march=native on an
/// AVX-512 CPU: avx512). Where the active path equals it, kernels call their
/// code as compiled, with no wrapper (the native build's results stay bitwise).
constexpr Isa compiled_isa() {
#if defined(__AVX512F__) && defined(__AVX512BW__) && defined(__AVX512DQ__) && defined(__AVX512VL__) && defined(__FMA__)
  return Isa::avx512;
#elif defined(__AVX2__) && defined(__FMA__)
  return Isa::avx2;
#else
  return Isa::generic;
#endif
}

namespace detail {
inline Isa choose_isa(std::string& note) {
  const Isa cpu = cpu_isa();
  const char* env = std::getenv("MSSPLACE_ISA");
  if (!env || !*env) return cpu;
  const auto want = parse_isa(env);
  if (!want) {
    note = std::string("MSSPLACE_ISA=") + env + " is not one of avx512, avx2, generic; running " + isa_name(cpu);
    return cpu;
  }
  if (static_cast<int>(*want) > static_cast<int>(cpu)) {
    note = std::string("MSSPLACE_ISA=") + env + " asks for more than this CPU has; running " + isa_name(cpu);
    return cpu;
  }
  return *want;
}
/// The active path: chosen once, when the state is first used (a function-local static,
/// so thread-safe), then only set_isa changes it.
struct IsaState {
  std::string note;         // why MSSPLACE_ISA was not followed; declared first: written by active's initialiser
  std::atomic<int> active;  // an Isa
  IsaState() : active(static_cast<int>(choose_isa(note))) {}
};
inline IsaState& isa_state() {
  static IsaState s;
  return s;
}
}  // namespace detail

/// The path the kernels run: MSSPLACE_ISA, else the CPU's best, chosen at the first use; set_isa changes it.
inline Isa active_isa() { return static_cast<Isa>(detail::isa_state().active.load(std::memory_order_acquire)); }

/// Why MSSPLACE_ISA was not followed (empty when it was, or was not set).
inline const std::string& isa_note() { return detail::isa_state().note; }

/// Forces a path from code; throws ValueError where the CPU cannot run it.
/// Not for use while kernels run on other threads.
inline void set_isa(Isa isa) {
  if (static_cast<int>(isa) > static_cast<int>(cpu_isa()))
    throw ValueError(std::string("set_isa: this CPU cannot run the ") + isa_name(isa) + " path (best: " +
                     isa_name(cpu_isa()) + ")");
  detail::isa_state().active.store(static_cast<int>(isa), std::memory_order_release);
}

/// One line for logs and benchmark contexts, e.g. "avx512 (cpu avx512, compiled generic)".
inline std::string isa_summary() {
  return std::string(isa_name(active_isa())) + " (cpu " + isa_name(cpu_isa()) + ", compiled " +
         isa_name(compiled_isa()) + ")";
}

}  // namespace mssplace
