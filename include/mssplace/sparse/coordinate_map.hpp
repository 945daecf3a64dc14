#pragma once
// CoordinateMap<D>: the ordered set of active sites of a sparse tensor at one
// tensor stride. Rows are int32 [b, x_1..x_D] (batch index first, spatial
// coordinates in the original voxel units, multiples of the stride). A flat
// open-addressing hash table maps a coordinate to its row; slots store the key
// itself (no indirection into the coordinate array), so a lookup touches one
// cache line in the common case.
#include <array>
#include <cstdint>
#include <cstring>
#include <vector>

#include "mssplace/core/error.hpp"
#include "mssplace/core/shape.hpp"

namespace mssplace::sparse {

/// floor(a / b) for b > 0, rounding toward minus infinity (C++ '/' truncates toward 0).
constexpr std::int64_t floor_div(std::int64_t a, std::int64_t b) {
  const std::int64_t q = a / b;
  return (a % b != 0 && a < 0) ? q - 1 : q;
}

/// Largest |spatial coordinate| accepted in a map: leaves headroom for stride rounding and
/// kernel offsets so that no intermediate overflows int32.
inline constexpr std::int64_t max_abs_coordinate = std::int64_t{1} << 30;

template <int D>
class CoordinateMap {
 public:
  static constexpr int width = D + 1;  ///< int32s per row: batch index + D spatial
  using Key = std::array<std::int32_t, width>;

  CoordinateMap() = default;
  explicit CoordinateMap(int stride) : stride_(stride) {}

  int stride() const { return stride_; }
  index_t size() const { return static_cast<index_t>(coords_.size() / width); }
  const std::int32_t* coords() const { return coords_.data(); }
  const std::int32_t* row(index_t r) const { return coords_.data() + r * width; }
  std::int32_t batch_of(index_t r) const { return coords_[static_cast<std::size_t>(r * width)]; }

  void reserve(index_t n) {
    coords_.reserve(static_cast<std::size_t>(n * width));
    rehash(capacity_for(n));
  }

  /// Row of key, or -1 when absent.
  std::int32_t find(const std::int32_t* key) const {
    if (slots_.empty()) return -1;
    std::size_t i = hash(key) & mask_;
    for (;;) {
      const Slot& s = slots_[i];
      if (s.row < 0) return -1;
      if (equal(s.key.data(), key)) return s.row;
      i = (i + 1) & mask_;
    }
  }
  std::int32_t find(const Key& k) const { return find(k.data()); }

  /// Inserts key if absent; returns its row and whether it was new.
  std::pair<std::int32_t, bool> insert(const std::int32_t* key) {
    if (static_cast<std::size_t>(size() + 1) * 4 > slots_.size()) rehash(capacity_for(size() + 1));
    std::size_t i = hash(key) & mask_;
    for (;;) {
      Slot& s = slots_[i];
      if (s.row < 0) {
        s.row = static_cast<std::int32_t>(size());
        std::memcpy(s.key.data(), key, sizeof(Key));
        coords_.insert(coords_.end(), key, key + width);
        return {s.row, true};
      }
      if (equal(s.key.data(), key)) return {s.row, false};
      i = (i + 1) & mask_;
    }
  }
  std::pair<std::int32_t, bool> insert(const Key& k) { return insert(k.data()); }

  /// Number of rows of each batch index 0..batch_size-1.
  std::vector<index_t> batch_counts(int batch_size) const {
    std::vector<index_t> n(static_cast<std::size_t>(batch_size), 0);
    for (index_t r = 0; r < size(); ++r) ++n[static_cast<std::size_t>(batch_of(r))];
    return n;
  }

 private:
  struct Slot {
    Key key;
    std::int32_t row = -1;
  };
  static std::size_t capacity_for(index_t n) {
    std::size_t c = 16;  // load factor <= 1/4: a miss ends after ~1.4 probes
    while (c < static_cast<std::size_t>(n) * 4) c *= 2;
    return c;
  }
  static bool equal(const std::int32_t* a, const std::int32_t* b) {
    for (int i = 0; i < width; ++i)
      if (a[i] != b[i]) return false;
    return true;
  }
  static std::size_t hash(const std::int32_t* k) {
    // Multiply-xorshift mix of the row (fast, good spread for lattice coordinates).
    std::uint64_t h = 0x9E3779B97F4A7C15ull;
    for (int i = 0; i < width; ++i) {
      h ^= static_cast<std::uint32_t>(k[i]);
      h *= 0xBF58476D1CE4E5B9ull;
      h ^= h >> 31;
    }
    return static_cast<std::size_t>(h);
  }
  void rehash(std::size_t cap) {
    if (cap <= slots_.size()) return;
    slots_.assign(cap, Slot{});
    mask_ = cap - 1;
    for (index_t r = 0; r < size(); ++r) {
      const std::int32_t* key = row(r);
      std::size_t i = hash(key) & mask_;
      while (slots_[i].row >= 0) i = (i + 1) & mask_;
      slots_[i].row = static_cast<std::int32_t>(r);
      std::memcpy(slots_[i].key.data(), key, sizeof(Key));
    }
  }

  int stride_ = 1;
  std::vector<std::int32_t> coords_;
  std::vector<Slot> slots_;
  std::size_t mask_ = 0;
};

}  // namespace mssplace::sparse
