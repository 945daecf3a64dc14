// EXPECT: check_residual_channels<16, 8>
// Residual adds the main path and the shortcut: with the identity shortcut a
// main path that changes 8 -> 16 channels cannot be added to its input.
#include <mssplace/compose/residual.hpp>
#include <mssplace/compose/sequential.hpp>
#include <mssplace/layers/activation.hpp>
#include <mssplace/layers/conv2d.hpp>

namespace ms = mssplace;

#ifdef MSSPLACE_SHOULD_FAIL
using Block = ms::Residual<ms::Sequential<ms::Conv2d<8, 16>, ms::ReLU<>>>;
#else
using Block = ms::Residual<ms::Sequential<ms::Conv2d<8, 8>, ms::ReLU<>>>;
#endif

int main() {
  ms::Rng rng(0);
  Block block(rng);
  (void)block;
  return 0;
}
