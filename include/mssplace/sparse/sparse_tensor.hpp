#pragma once
// SparseTensor<D, T>: features [N, C] on the Context's tape plus the coordinate
// map they live on (a tensor stride inside a shared CoordinateManager). Copies
// are shallow. Row r of the features belongs to row r of map().
#include <memory>

#include "mssplace/autograd/context.hpp"
#include "mssplace/sparse/coordinate_manager.hpp"

namespace mssplace::sparse {

template <int D, class T = float>
struct SparseTensor {
  using scalar_type = T;
  static constexpr int dimension = D;

  Var<T> feats;                                     ///< [N, C]
  std::shared_ptr<CoordinateManager<D>> manager;    ///< owns the maps of this batch
  int stride = 1;                                   ///< tensor stride (all axes)

  const CoordinateMap<D>& map() const { return manager->map(stride); }
  index_t size() const { return feats.dim(0); }
  index_t channels() const { return feats.dim(1); }
  int batch_size() const { return manager->batch_size(); }
  Context<T>& context() const { return feats.context(); }
  /// Coordinates as an int32 tensor [N, D+1] (a copy).
  Tensor<std::int32_t> coordinates() const {
    const auto& m = map();
    auto t = Tensor<std::int32_t>::empty(Shape{m.size(), D + 1});
    std::copy(m.coords(), m.coords() + t.numel(), t.data());
    return t;
  }
  /// Same map, new features (rows must match).
  SparseTensor with_feats(Var<T> f) const {
    MSSPLACE_CHECK(f.dim(0) == size(), ShapeError, "sparse: new features have ", f.dim(0), " rows, the map has ",
                   size());
    return SparseTensor{f, manager, stride};
  }
};

/// A sparse tensor from int32 coordinates [N, D+1] (batch index first) and features [N, C]
/// on a fresh coordinate manager; the coordinates are validated (see CoordinateManager).
template <int D, class T>
SparseTensor<D, T> make_sparse(Context<T>& ctx, const Tensor<std::int32_t>& coords, const Tensor<T>& feats,
                               bool requires_grad = false) {
  MSSPLACE_CHECK(feats.rank() == 2 && feats.dim(0) == coords.dim(0), ShapeError, "sparse: features have shape ",
                 feats.shape().str(), ", expected [", coords.dim(0), ", C] (one row per coordinate row)");
  auto mgr = std::make_shared<CoordinateManager<D>>(coords);
  return SparseTensor<D, T>{ctx.input(feats, requires_grad), std::move(mgr), 1};
}

/// Two tensors may be combined row by row only on one map (same manager and stride).
template <int D, class T>
void check_same_map(const char* op, const SparseTensor<D, T>& a, const SparseTensor<D, T>& b) {
  MSSPLACE_CHECK(a.manager == b.manager && a.stride == b.stride, ValueError, op,
                 ": operands live on different coordinate maps (tensor strides ", a.stride, " and ", b.stride,
                 a.manager == b.manager ? "" : ", different managers", ")");
}

}  // namespace mssplace::sparse
