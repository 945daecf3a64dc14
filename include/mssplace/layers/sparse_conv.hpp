#pragma once
// Sparse convolution layers (MinkowskiEngine's MinkowskiConvolution and
// MinkowskiConvolutionTranspose, no bias). One parameter "kernel":
// [K^D, Cin, Cout], or [Cin, Cout] for K = 1 (ME stores 1x1 kernels 2-D).
// Initialisation (reference §5.6): SparseConv kaiming_normal(fan_out, relu) with ME's
// fans (3-D: fan_out = Cout K^D; 2-D: dim 0 taken as fan_out, std = sqrt(2 / Cin));
// SparseConvTranspose keeps ME's default U(+-1/sqrt(Cout K^D)).
#include <cmath>
#include <string_view>

#include "mssplace/autograd/context.hpp"
#include "mssplace/layers/init.hpp"
#include "mssplace/sparse/sparse_conv.hpp"

namespace mssplace {

namespace detail {
inline Shape sparse_kernel_shape(int kernel, int dim, int cin, int cout) {
  const int V = sparse::kernel_volume(kernel, dim);
  return V == 1 ? Shape{cin, cout} : Shape{V, cin, cout};
}
template <int D, class T>
void check_sparse_channels(const char* layer, const sparse::SparseTensor<D, T>& x, int cin) {
  MSSPLACE_CHECK(x.channels() == cin, ShapeError, layer, ": input has ", x.channels(), " channels, expected ", cin);
}
}  // namespace detail

template <int D, int Cin, int Cout, class T = float>
struct SparseConv {
  static_assert(D >= 1 && Cin >= 1 && Cout >= 1, "SparseConv: dimension and channel counts must be positive");
  using scalar_type = T;
  using input_type = sparse::SparseTensor<D, T>;
  using output_type = sparse::SparseTensor<D, T>;
  static constexpr int in_channels = Cin, out_channels = Cout, dimension = D;
  struct Options {
    int kernel = 3;
    int stride = 1;
  };

  explicit SparseConv(Rng& rng, Options o = {}) : opt(o), kernel(detail::sparse_kernel_shape(o.kernel, D, Cin, Cout)) {
    MSSPLACE_CHECK(o.kernel >= 1 && o.stride >= 1, ValueError, "SparseConv: kernel ", o.kernel, " and stride ",
                   o.stride, " must be >= 1");
    const double fan_out = kernel.value.rank() == 3 ? double(Cout) * kernel.value.dim(0) : double(Cin);
    init::normal(kernel.value, rng, 0.0, std::sqrt(2.0 / fan_out));
  }

  output_type forward(Context<T>& ctx, const input_type& x) {
    detail::check_sparse_channels("SparseConv", x, Cin);
    return sparse::conv(x, ctx.param(kernel), {opt.kernel, opt.stride});
  }
  template <class V>
  void visit_parameters(V& v) {
    v(std::string_view("kernel"), kernel);
  }

  Options opt;
  Param<T> kernel;
};

template <int D, int Cin, int Cout, class T = float>
struct SparseConvTranspose {
  using scalar_type = T;
  using input_type = sparse::SparseTensor<D, T>;
  using output_type = sparse::SparseTensor<D, T>;
  static constexpr int in_channels = Cin, out_channels = Cout, dimension = D;
  struct Options {
    int kernel = 2;
    int stride = 2;
  };

  explicit SparseConvTranspose(Rng& rng, Options o = {})
      : opt(o), kernel(detail::sparse_kernel_shape(o.kernel, D, Cin, Cout)) {
    MSSPLACE_CHECK(o.kernel >= 1 && o.stride >= 1, ValueError, "SparseConvTranspose: kernel ", o.kernel,
                   " and stride ", o.stride, " must be >= 1");
    const double bound = 1.0 / std::sqrt(double(Cout) * sparse::kernel_volume(o.kernel, D));
    init::uniform(kernel.value, rng, -bound, bound);
  }

  output_type forward(Context<T>& ctx, const input_type& x) {
    detail::check_sparse_channels("SparseConvTranspose", x, Cin);
    return sparse::conv_transpose(x, ctx.param(kernel), {opt.kernel, opt.stride});
  }
  template <class V>
  void visit_parameters(V& v) {
    v(std::string_view("kernel"), kernel);
  }

  Options opt;
  Param<T> kernel;
};

}  // namespace mssplace
