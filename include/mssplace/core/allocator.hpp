#pragma once
// Caching allocator for tensor storage. glibc returns big freed blocks to the
// OS and page-faults them in again on the next op, which costs PyTorch 15-35%
// on this machine (shared/docs/pytorch-baseline.md §7). We keep freed blocks in
// per-size-class free lists and hand them out again: after the first training
// step, a step allocates nothing from the OS. Blocks are 64-byte aligned.
#include <cstddef>
#include <cstdlib>
#include <memory>
#include <mutex>
#include <new>
#include <type_traits>
#include <vector>

namespace mssplace {

class BufferPool {
 public:
  static constexpr std::size_t alignment = 64;

  /// The process-wide pool used by Tensor.
  static BufferPool& global() {
    static BufferPool* pool = new BufferPool();  // leaked on purpose: outlives static tensors
    return *pool;
  }

  void* allocate(std::size_t bytes) {
    if (bytes == 0) bytes = alignment;
    const int cls = size_class(bytes);
    if (cls >= 0) {
      std::lock_guard<std::mutex> lock(mutex_);
      auto& list = free_[cls];
      if (!list.empty()) {
        void* p = list.back();
        list.pop_back();
        cached_bytes_ -= class_bytes(cls);
        return p;
      }
    }
    const std::size_t n = cls >= 0 ? class_bytes(cls) : round_up(bytes);
    void* p = std::aligned_alloc(alignment, n);
    if (!p) throw std::bad_alloc();
    return p;
  }

  void deallocate(void* p, std::size_t bytes) noexcept {
    if (!p) return;
    if (bytes == 0) bytes = alignment;
    const int cls = size_class(bytes);
    if (cls >= 0) {
      std::lock_guard<std::mutex> lock(mutex_);
      if (cached_bytes_ + class_bytes(cls) <= limit_bytes_) {
        try {
          free_[cls].push_back(p);
          cached_bytes_ += class_bytes(cls);
          return;
        } catch (...) {
        }
      }
    }
    std::free(p);
  }

  /// Returns every cached block to the OS.
  void release_cached() {
    std::lock_guard<std::mutex> lock(mutex_);
    for (auto& list : free_) {
      for (void* p : list) std::free(p);
      list.clear();
    }
    cached_bytes_ = 0;
  }
  /// Upper bound on cached (free) bytes; larger frees go back to the OS.
  void set_cache_limit(std::size_t bytes) {
    std::lock_guard<std::mutex> lock(mutex_);
    limit_bytes_ = bytes;
  }
  std::size_t cached_bytes() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return cached_bytes_;
  }

 private:
  // Size classes: powers of two split in 4 steps (x1, x1.25, x1.5, x1.75), so
  // at most 25% of a block is wasted. Blocks under 4 KiB are not cached.
  static constexpr int num_classes = 4 * 40;
  static std::size_t round_up(std::size_t b) { return (b + alignment - 1) / alignment * alignment; }
  static int size_class(std::size_t bytes) {
    if (bytes < 4096) return -1;
    int e = 63 - __builtin_clzll(static_cast<unsigned long long>(bytes));  // 2^e <= bytes
    const std::size_t base = std::size_t{1} << e;
    int step = 0;
    while (step < 4 && base + (base / 4) * step < bytes) ++step;
    if (step == 4) {
      ++e;
      step = 0;
    }
    const int cls = e * 4 + step;
    return cls < num_classes ? cls : -1;
  }
  static std::size_t class_bytes(int cls) {
    const std::size_t base = std::size_t{1} << (cls / 4);
    return round_up(base + (base / 4) * (cls % 4));
  }

  mutable std::mutex mutex_;
  std::vector<void*> free_[num_classes];
  std::size_t cached_bytes_ = 0;
  std::size_t limit_bytes_ = std::size_t{8} << 30;
};

/// An uninitialised array of n T (trivial T) from the global pool, given back to it when the
/// last owner goes: for op buffers other than tensors (max pooling's argmax indices) that would
/// otherwise be page-faulted in again every step.
template <class T>
std::shared_ptr<T[]> pooled_array(std::size_t n) {
  static_assert(std::is_trivially_default_constructible_v<T> && std::is_trivially_destructible_v<T>,
                "pooled_array: T must be a trivial type (its elements are neither constructed nor destroyed)");
  const std::size_t bytes = n * sizeof(T);
  T* p = static_cast<T*>(BufferPool::global().allocate(bytes));
  return std::shared_ptr<T[]>(p, [bytes](T* q) { BufferPool::global().deallocate(q, bytes); });
}

}  // namespace mssplace
