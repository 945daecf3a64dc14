// EXPECT: check_layer<1, NotALayer>
// An element of a Sequential that is not a Layer is reported with its index
// and the requirement it misses (here: no input_type / output_type / forward).
#include <mssplace/compose/sequential.hpp>
#include <mssplace/layers/activation.hpp>
#include <mssplace/layers/linear.hpp>

namespace ms = mssplace;

struct NotALayer {
  struct Options {};
  explicit NotALayer(ms::Rng&, Options = {}) {}
  ms::Var<float> operator()(const ms::Var<float>& x) { return x; }  // a functor, not a layer
};

#ifdef MSSPLACE_SHOULD_FAIL
using Net = ms::Sequential<ms::Linear<4, 8>, NotALayer, ms::ReLU<>>;
#else
using Net = ms::Sequential<ms::Linear<4, 8>, ms::ReLU<>>;
#endif

int main() {
  ms::Rng rng(0);
  Net net(rng);
  (void)net;
  return 0;
}
