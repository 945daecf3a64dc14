#pragma once
// Tensor<T>: a contiguous, row-major, 64-byte-aligned array with a Shape.
// Copies are shallow (they share storage, like torch.Tensor); clone() copies
// the data. Storage comes from the caching BufferPool. Eigen::Map views give
// GEMM access without copies: matrix() sees [N, ...] as N x (numel/N).
#include <Eigen/Core>
#include <algorithm>
#include <cstring>
#include <memory>
#include <vector>

#include "mssplace/core/allocator.hpp"
#include "mssplace/core/error.hpp"
#include "mssplace/core/shape.hpp"

namespace mssplace {

template <class T>
using RowMatrix = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
template <class T>
using MatrixMap = Eigen::Map<RowMatrix<T>, Eigen::Aligned64>;
template <class T>
using ConstMatrixMap = Eigen::Map<const RowMatrix<T>, Eigen::Aligned64>;
template <class T>
using RowVectorMap = Eigen::Map<Eigen::Matrix<T, 1, Eigen::Dynamic>, Eigen::Aligned64>;
template <class T>
using ConstRowVectorMap = Eigen::Map<const Eigen::Matrix<T, 1, Eigen::Dynamic>, Eigen::Aligned64>;
template <class T>
using ArrayMap = Eigen::Map<Eigen::Array<T, Eigen::Dynamic, 1>, Eigen::Aligned64>;
template <class T>
using ConstArrayMap = Eigen::Map<const Eigen::Array<T, Eigen::Dynamic, 1>, Eigen::Aligned64>;

namespace detail {
template <class T>
struct Storage {
  T* data = nullptr;
  std::size_t bytes = 0;
  explicit Storage(std::size_t n) : bytes(n * sizeof(T)) {
    data = static_cast<T*>(BufferPool::global().allocate(bytes));
  }
  ~Storage() { BufferPool::global().deallocate(data, bytes); }
  Storage(const Storage&) = delete;
  Storage& operator=(const Storage&) = delete;
};
}  // namespace detail

template <class T = float>
class Tensor {
 public:
  using scalar_type = T;

  Tensor() = default;
  /// Zero-filled tensor of the given shape.
  explicit Tensor(const Shape& shape) : Tensor(empty(shape)) { fill(T(0)); }

  /// Uninitialised tensor (contents unspecified); use when every element is written.
  static Tensor empty(const Shape& shape) {
    Tensor t;
    t.shape_ = shape;
    t.storage_ = std::make_shared<detail::Storage<T>>(static_cast<std::size_t>(shape.numel()));
    return t;
  }
  static Tensor zeros(const Shape& shape) { return Tensor(shape); }
  static Tensor full(const Shape& shape, T value) {
    Tensor t = empty(shape);
    t.fill(value);
    return t;
  }
  /// Copies values (row-major) into a new tensor; the count must match the shape.
  static Tensor from(const Shape& shape, const std::vector<T>& values) {
    MSSPLACE_CHECK(static_cast<index_t>(values.size()) == shape.numel(), ShapeError, "Tensor::from: ",
                   values.size(), " values for shape ", shape.str(), " (", shape.numel(), " elements)");
    Tensor t = empty(shape);
    std::copy(values.begin(), values.end(), t.data());
    return t;
  }

  bool defined() const { return storage_ != nullptr; }
  const Shape& shape() const { return shape_; }
  int rank() const { return shape_.rank(); }
  index_t dim(int i) const { return shape_.dim(i); }
  index_t numel() const { return shape_.numel(); }

  T* data() { return storage_ ? storage_->data : nullptr; }
  const T* data() const { return storage_ ? storage_->data : nullptr; }
  T& operator[](index_t i) { return storage_->data[i]; }
  const T& operator[](index_t i) const { return storage_->data[i]; }

  /// Bounds-checked element access by multi-index.
  template <class... I>
  T& at(I... idx) {
    return storage_->data[offset({static_cast<index_t>(idx)...})];
  }
  template <class... I>
  const T& at(I... idx) const {
    return storage_->data[offset({static_cast<index_t>(idx)...})];
  }

  void fill(T v) { std::fill_n(data(), numel(), v); }
  void zero() { fill(T(0)); }

  /// Deep copy.
  Tensor clone() const {
    Tensor t = empty(shape_);
    if (numel()) std::memcpy(t.data(), data(), static_cast<std::size_t>(numel()) * sizeof(T));
    return t;
  }
  /// Same storage, new shape with the same number of elements.
  Tensor reshape(const Shape& s) const {
    MSSPLACE_CHECK(s.numel() == numel(), ShapeError, "reshape: cannot view ", shape_.str(), " as ", s.str());
    Tensor t = *this;
    t.shape_ = s;
    return t;
  }
  /// True when both share one storage buffer.
  bool same_storage(const Tensor& o) const { return storage_ == o.storage_; }

  /// [d0, rest...] seen as a d0 x (numel/d0) row-major matrix (rank-1: n x 1).
  MatrixMap<T> matrix() { return {data(), rows(), cols()}; }
  ConstMatrixMap<T> matrix() const { return {data(), rows(), cols()}; }
  /// Row-major matrix view with explicit extents (rows*cols must equal numel).
  MatrixMap<T> matrix(index_t r, index_t c) {
    check_view(r, c);
    return {data(), r, c};
  }
  ConstMatrixMap<T> matrix(index_t r, index_t c) const {
    check_view(r, c);
    return {data(), r, c};
  }
  /// All elements as a 1 x numel row vector (for rowwise broadcasts).
  RowVectorMap<T> row_vector() { return {data(), numel()}; }
  ConstRowVectorMap<T> row_vector() const { return {data(), numel()}; }
  ArrayMap<T> array() { return {data(), numel()}; }
  ConstArrayMap<T> array() const { return {data(), numel()}; }

  std::vector<T> to_vector() const { return std::vector<T>(data(), data() + numel()); }

  /// Element type conversion (copy).
  template <class U>
  Tensor<U> cast() const {
    Tensor<U> t = Tensor<U>::empty(shape_);
    for (index_t i = 0; i < numel(); ++i) t[i] = static_cast<U>((*this)[i]);
    return t;
  }

 private:
  index_t rows() const { return rank() == 0 ? 1 : shape_[0]; }
  index_t cols() const { return rank() <= 1 ? 1 : (shape_[0] ? numel() / shape_[0] : 0); }
  void check_view(index_t r, index_t c) const {
    MSSPLACE_CHECK(r * c == numel(), ShapeError, "matrix view ", r, "x", c, " of tensor ", shape_.str());
  }
  index_t offset(std::initializer_list<index_t> idx) const {
    MSSPLACE_CHECK(static_cast<int>(idx.size()) == rank(), ShapeError, "Tensor::at: ", idx.size(),
                   " indices for shape ", shape_.str());
    index_t off = 0;
    int d = 0;
    for (index_t i : idx) {
      MSSPLACE_CHECK(i >= 0 && i < shape_[d], ShapeError, "Tensor::at: index ", i, " out of range in dim ", d,
                     " of ", shape_.str());
      off = off * shape_[d] + i;
      ++d;
    }
    return off;
  }

  std::shared_ptr<detail::Storage<T>> storage_;
  Shape shape_;
};

/// Throws ShapeError naming op, what was expected and what came.
inline void check_shape(const char* op, const char* what, const Shape& actual, const Shape& expected) {
  MSSPLACE_CHECK(actual == expected, ShapeError, op, ": ", what, " has shape ", actual.str(), ", expected ",
                 expected.str());
}
inline void check_rank(const char* op, const char* what, const Shape& actual, int rank) {
  MSSPLACE_CHECK(actual.rank() == rank, ShapeError, op, ": ", what, " has shape ", actual.str(), ", expected rank ",
                 rank);
}

}  // namespace mssplace
