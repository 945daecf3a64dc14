#pragma once
// Shape: the extents of a contiguous row-major tensor, up to 8 dimensions,
// written [N, C, H, W] in messages (the notation used throughout the docs).
#include <array>
#include <cstdint>
#include <initializer_list>
#include <string>

#include "mssplace/core/error.hpp"

namespace mssplace {

using index_t = std::int64_t;

class Shape {
 public:
  static constexpr int max_rank = 8;

  Shape() = default;
  Shape(std::initializer_list<index_t> dims) {
    MSSPLACE_CHECK(dims.size() <= max_rank, ShapeError, "Shape: rank ", dims.size(), " exceeds ", max_rank);
    for (index_t d : dims) push_back(d);
  }
  template <class It>
  Shape(It first, It last) {
    for (; first != last; ++first) push_back(static_cast<index_t>(*first));
  }

  void push_back(index_t d) {
    MSSPLACE_CHECK(rank_ < max_rank, ShapeError, "Shape: rank exceeds ", max_rank);
    MSSPLACE_CHECK(d >= 0, ShapeError, "Shape: negative extent ", d);
    dims_[rank_++] = d;
  }

  int rank() const { return rank_; }
  index_t operator[](int i) const { return dims_[static_cast<std::size_t>(i)]; }
  index_t& operator[](int i) { return dims_[static_cast<std::size_t>(i)]; }
  /// Extent of dimension i; negative i counts from the end (-1 = last).
  index_t dim(int i) const {
    if (i < 0) i += rank_;
    MSSPLACE_CHECK(i >= 0 && i < rank_, ShapeError, "Shape: dimension ", i, " out of range for ", str());
    return dims_[static_cast<std::size_t>(i)];
  }
  index_t numel() const {
    index_t n = 1;
    for (int i = 0; i < rank_; ++i) n *= dims_[static_cast<std::size_t>(i)];
    return n;
  }
  const index_t* begin() const { return dims_.data(); }
  const index_t* end() const { return dims_.data() + rank_; }

  friend bool operator==(const Shape& a, const Shape& b) {
    if (a.rank_ != b.rank_) return false;
    for (int i = 0; i < a.rank_; ++i)
      if (a[i] != b[i]) return false;
    return true;
  }

  std::string str() const {
    std::string s = "[";
    for (int i = 0; i < rank_; ++i) {
      if (i) s += ", ";
      s += std::to_string(dims_[static_cast<std::size_t>(i)]);
    }
    return s + "]";
  }

 private:
  std::array<index_t, max_rank> dims_{};
  int rank_ = 0;
};

inline std::ostream& operator<<(std::ostream& os, const Shape& s) { return os << s.str(); }

}  // namespace mssplace
