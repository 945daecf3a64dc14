// EXPECT: check_link<1, 128, 64>
// Sequential checks static channel counts link by link, carrying the count
// through channel-agnostic layers (ReLU): layer 0 gives 128 channels, the
// ReLU at index 1 passes them on, and layer 2 wants 64.
#include <mssplace/compose/sequential.hpp>
#include <mssplace/layers/activation.hpp>
#include <mssplace/layers/conv2d.hpp>

namespace ms = mssplace;

#ifdef MSSPLACE_SHOULD_FAIL
using Net = ms::Sequential<ms::Conv2d<3, 128>, ms::ReLU<>, ms::Conv2d<64, 64>>;
#else
using Net = ms::Sequential<ms::Conv2d<3, 128>, ms::ReLU<>, ms::Conv2d<128, 64>>;
#endif

int main() {
  ms::Rng rng(0);
  Net net(rng);
  return Net::out_channels == 64 ? 0 : 1;
}
