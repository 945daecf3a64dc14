#pragma once
// CoordinateManager<D>: owns the coordinate maps of one batch (one per tensor
// stride, created lazily by strided convs and reused by transposed convs, which
// is what makes the FPN's lateral additions line up; reference §6.5) and caches
// kernel maps per (input stride, output stride, kernel, stride, transposed), so
// every layer that convolves the same maps with the same kernel shares one map.
// Sparse tensors hold a shared_ptr to their manager; a new batch gets a new one.
#include <algorithm>
#include <cstdlib>
#include <map>
#include <memory>
#include <sstream>
#include <tuple>

#include "mssplace/core/tensor.hpp"
#include "mssplace/sparse/kernel_map.hpp"

namespace mssplace::sparse {

template <int D>
class CoordinateManager {
 public:
  /// Starts a manager from input coordinates [N, D+1] (int32, batch index first, stride 1).
  /// Checks: rank and width, N > 0, batch indices 0..B-1 with every sample non-empty
  /// (B = max index + 1), |coordinates| < 2^30, no duplicate rows. Errors name the sample.
  explicit CoordinateManager(const Tensor<std::int32_t>& coords, int stride = 1) {
    constexpr int W = D + 1;
    MSSPLACE_CHECK(coords.rank() == 2 && coords.dim(1) == W, ShapeError, "sparse: coordinates have shape ",
                   coords.shape().str(), ", expected [N, ", W, "] (batch index first)");
    const index_t n = coords.dim(0);
    MSSPLACE_CHECK(n > 0, ValueError, "sparse: empty point cloud (0 coordinate rows)");
    MSSPLACE_CHECK(n < (index_t{1} << 31), ValueError, "sparse: ", n, " rows exceed int32 row indices");
    const std::int32_t* c = coords.data();
    std::int32_t max_b = -1;
    for (index_t r = 0; r < n; ++r) {
      const std::int32_t b = c[r * W];
      MSSPLACE_CHECK(b >= 0, ValueError, "sparse: row ", r, " has negative batch index ", b);
      max_b = std::max(max_b, b);
      for (int a = 1; a < W; ++a) {
        MSSPLACE_CHECK(std::abs(std::int64_t{c[r * W + a]}) < max_abs_coordinate, ValueError, "sparse: sample ", b,
                       " row ", r, ": coordinate ", c[r * W + a], " out of range (|c| must be < 2^30)");
        MSSPLACE_CHECK(c[r * W + a] % stride == 0, ValueError, "sparse: sample ", b, " row ", r, ": coordinate ",
                       c[r * W + a], " is not a multiple of the tensor stride ", stride);
      }
    }
    batch_size_ = max_b + 1;
    auto m = std::make_shared<CoordinateMap<D>>(stride);
    m->reserve(n);
    std::vector<index_t> count(static_cast<std::size_t>(batch_size_), 0);
    for (index_t r = 0; r < n; ++r) {
      const auto [row, fresh] = m->insert(c + r * W);
      if (!fresh) {
        std::ostringstream os;
        os << "(";
        for (int a = 1; a < W; ++a) os << (a > 1 ? ", " : "") << c[r * W + a];
        os << ")";
        fail<ValueError>("sparse: sample ", c[r * W], ": duplicate voxel ", os.str(), " at rows ", row, " and ", r);
      }
      ++count[static_cast<std::size_t>(c[r * W])];
    }
    for (int b = 0; b < batch_size_; ++b)
      MSSPLACE_CHECK(count[static_cast<std::size_t>(b)] > 0, ValueError, "sparse: sample ", b,
                     " has no points (batch indices must be 0..B-1 without gaps; B = ", batch_size_, ")");
    maps_[stride] = std::move(m);
  }

  int batch_size() const { return batch_size_; }
  bool has_map(int stride) const { return maps_.count(stride) != 0; }
  const CoordinateMap<D>& map(int stride) const { return *map_ptr(stride); }
  std::shared_ptr<const CoordinateMap<D>> map_ptr(int stride) const {
    auto it = maps_.find(stride);
    MSSPLACE_CHECK(it != maps_.end(), ValueError, "sparse: no coordinate map at tensor stride ", stride);
    return it->second;
  }

  /// The map at stride in_stride * factor, created from the map at in_stride if needed.
  int strided(int in_stride, int factor) {
    const int s = in_stride * factor;
    if (!has_map(s)) maps_[s] = std::make_shared<CoordinateMap<D>>(strided_map(map(in_stride), s));
    return s;
  }
  /// The map a transposed conv (kernel, factor) from in_stride outputs: the existing map at
  /// in_stride / factor if there is one, else input sites plus kernel offsets.
  int transposed(int in_stride, int kernel, int factor) {
    MSSPLACE_CHECK(in_stride % factor == 0, ValueError, "sparse: transposed conv with stride ", factor,
                   " from tensor stride ", in_stride, " (must divide it)");
    const int s = in_stride / factor;
    if (!has_map(s)) maps_[s] = std::make_shared<CoordinateMap<D>>(transposed_map(map(in_stride), kernel, s));
    return s;
  }

  /// Kernel map of a conv from the map at in_stride to the map at out_stride (cached).
  std::shared_ptr<const KernelMap> kernel_map(int in_stride, int out_stride, KernelSpec spec) {
    const auto key = std::make_tuple(in_stride, out_stride, spec.kernel, spec.stride, spec.transposed);
    auto it = kernel_maps_.find(key);
    if (it != kernel_maps_.end()) {
      ++hits_;
      return it->second;
    }
    ++builds_;
    const auto& in = map(in_stride);
    const auto& out = map(out_stride);
    KernelMap km;
    if (!spec.transposed) {
      if (spec.stride > 1 && spec.kernel == spec.stride && spec.kernel % 2 == 0)
        km = build_tiling_kernel_map(in, out, spec.kernel, in_stride);
      else
        km = build_kernel_map(in, out, spec.kernel, in_stride, in_stride == out_stride);
    } else {
      // Forward map from the output (finer) map to the input map, offsets at the output stride.
      if (spec.stride > 1 && spec.kernel == spec.stride && spec.kernel % 2 == 0 && out_stride * spec.stride == in_stride)
        km = build_tiling_kernel_map(out, in, spec.kernel, out_stride).swapped();
      else
        km = build_kernel_map(out, in, spec.kernel, out_stride, in_stride == out_stride).swapped();
    }
    auto p = std::make_shared<const KernelMap>(std::move(km));
    kernel_maps_[key] = p;
    return p;
  }

  std::size_t kernel_map_builds() const { return builds_; }
  std::size_t kernel_map_hits() const { return hits_; }
  std::size_t num_maps() const { return maps_.size(); }

 private:
  std::map<int, std::shared_ptr<CoordinateMap<D>>> maps_;
  std::map<std::tuple<int, int, int, int, bool>, std::shared_ptr<const KernelMap>> kernel_maps_;
  int batch_size_ = 0;
  std::size_t builds_ = 0, hits_ = 0;
};

}  // namespace mssplace::sparse
