#pragma once
// Per-thread scratch for kernels: one growing buffer per thread, element type and Tag,
// reused from call to call (nothing allocated and nothing page-faulted in the steady
// state) and 64-byte aligned like the pool's tensors. The alignment matters for more than
// speed: Eigen's sums over a Map peel an unaligned head, so a buffer whose address varied
// from run to run would change the order of the additions, and a resumed run would no
// longer repeat an uninterrupted one bit for bit.
// A thread holds one buffer of a given (T, Tag) at a time: a second call hands out the
// same memory again. Code that needs two at once asks for distinct Tags.
#include <cstddef>
#include <cstdint>
#include <vector>

namespace mssplace {

/// At least n values of T for this thread, 64-byte aligned, contents unspecified.
template <class T, int Tag = 0>
T* thread_scratch(std::size_t n) {
  static_assert(sizeof(T) <= 64 && 64 % sizeof(T) == 0, "thread_scratch: T must divide a 64-byte line");
  constexpr std::size_t pad = 64 / sizeof(T);
  thread_local std::vector<T> s;
  if (s.size() < n + pad) s.resize(n + pad);
  const auto p = reinterpret_cast<std::uintptr_t>(s.data());
  return reinterpret_cast<T*>((p + 63) & ~std::uintptr_t{63});
}

}  // namespace mssplace
