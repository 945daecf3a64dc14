// EXPECT: check_type_link<0, mssplace::Var<float>, mssplace::Var<double> >
// Adjacent layers must agree on the value type: a float layer cannot feed a
// double one (the same check rejects a dense Var fed to a sparse layer).
#include <mssplace/compose/sequential.hpp>
#include <mssplace/layers/activation.hpp>
#include <mssplace/layers/linear.hpp>

namespace ms = mssplace;

#ifdef MSSPLACE_SHOULD_FAIL
using Net = ms::Sequential<ms::Linear<4, 8, float>, ms::ReLU<double>>;
#else
using Net = ms::Sequential<ms::Linear<4, 8, float>, ms::ReLU<float>>;
#endif

int main() {
  ms::Rng rng(0);
  Net net(rng);
  (void)net;
  return 0;
}
