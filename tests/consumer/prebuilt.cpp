// A consumer of the installed mssplace::prebuilt: the float MSSPlaceLIST and its image branch
// come compiled from the library (MSSPLACE_PREBUILT), this file does not instantiate them.
#include <cmath>
#include <iostream>
#include <mssplace/mssplace.hpp>
#ifndef MSSPLACE_PREBUILT
#error "mssplace::prebuilt should define MSSPLACE_PREBUILT for its consumers"
#endif
int main() {
  mssplace::Rng rng(1);
  mssplace::MSSPlaceLIST<float> model(rng);
  mssplace::Context<float> ctx(mssplace::Mode::eval);
  mssplace::NoGradGuard<float> ng(ctx);
  auto x = ctx.input(mssplace::Tensor<float>::full({1, 3, 64, 80}, 0.5f));
  auto d = model.template get<0>().forward(ctx, x);
  if (d.shape() == mssplace::Shape{1, 256} && std::isfinite(d.value()[0])) std::cout << "prebuilt ok\n";
  return 0;
}
