#pragma once
// Prefetcher: items 0 .. n-1 of a load function, loaded ahead on background
// threads into a bounded queue and handed out in order, so that loading
// overlaps the consumer's work. Deterministic when load(k) depends only on k
// (the trainer seeds batch k's Rng from (run seed, epoch, k)): the same items
// whatever the thread timing. An exception thrown by load(k) is rethrown by the
// next() that would have returned item k. These threads should only do I/O and
// decoding; the compute pool stays OpenMP's.
#include <condition_variable>
#include <cstddef>
#include <exception>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include "mssplace/core/error.hpp"

namespace mssplace::data {

struct PrefetchOptions {
  int workers = 1;  ///< background threads (0 = load in next() on the calling thread)
  int queue = 1;    ///< items loaded ahead at most
};

template <class Item>
class Prefetcher {
 public:
  using LoadFn = std::function<Item(std::size_t k)>;

  Prefetcher(LoadFn load, std::size_t count, PrefetchOptions o = {}) : load_(std::move(load)), count_(count), opt_(o) {
    MSSPLACE_CHECK(opt_.queue >= 1 && opt_.workers >= 0, ValueError, "Prefetcher: queue ", opt_.queue, ", workers ",
                   opt_.workers);
    for (int w = 0; w < opt_.workers; ++w) threads_.emplace_back([this] { work(); });
  }
  Prefetcher(const Prefetcher&) = delete;
  Prefetcher& operator=(const Prefetcher&) = delete;
  ~Prefetcher() {
    {
      std::lock_guard<std::mutex> lk(mu_);
      stop_ = true;
    }
    cv_.notify_all();
    for (auto& t : threads_) t.join();
  }

  std::size_t size() const { return count_; }

  /// The next item in order, or nullopt after the last one.
  std::optional<Item> next() {
    std::unique_lock<std::mutex> lk(mu_);
    if (consumed_ >= count_) return std::nullopt;
    const std::size_t k = consumed_;
    if (threads_.empty()) {
      lk.unlock();
      Slot s = load(k);
      lk.lock();
      ready_.emplace(k, std::move(s));
    } else {
      cv_.wait(lk, [&] { return ready_.count(k) > 0; });
    }
    Slot s = std::move(ready_.at(k));
    ready_.erase(k);
    ++consumed_;
    lk.unlock();
    cv_.notify_all();
    if (s.error) std::rethrow_exception(s.error);
    return std::move(s.item);
  }

 private:
  struct Slot {
    std::optional<Item> item;
    std::exception_ptr error;
  };

  Slot load(std::size_t k) {
    Slot s;
    try {
      s.item.emplace(load_(k));
    } catch (...) {
      s.error = std::current_exception();
    }
    return s;
  }

  void work() {
    for (;;) {
      std::size_t k;
      {
        std::unique_lock<std::mutex> lk(mu_);
        cv_.wait(lk, [&] { return stop_ || claimed_ >= count_ || claimed_ < consumed_ + static_cast<std::size_t>(opt_.queue); });
        if (stop_ || claimed_ >= count_) return;
        k = claimed_++;
      }
      Slot s = load(k);
      {
        std::lock_guard<std::mutex> lk(mu_);
        ready_.emplace(k, std::move(s));
      }
      cv_.notify_all();
    }
  }

  LoadFn load_;
  std::size_t count_;
  PrefetchOptions opt_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::map<std::size_t, Slot> ready_;
  std::size_t claimed_ = 0, consumed_ = 0;
  bool stop_ = false;
  std::vector<std::thread> threads_;  // last: they start once everything above exists
};

}  // namespace mssplace::data
