// Compile-time probe: the umbrella header, MSSPlaceLIST, and one image-branch eval forward
// (tools/compile_probe/measure.sh). The installed-package test builds it too, linked with
// mssplace::prebuilt (tests/consumer): with MSSPLACE_PREBUILT the float models come compiled
// from the library and this file does not instantiate them.
#include <cmath>
#include <cstdio>
#include <mssplace/mssplace.hpp>
int main() {
  mssplace::Rng rng(1);
  mssplace::MSSPlaceLIST<float> model(rng);
  mssplace::Context<float> ctx(mssplace::Mode::eval);
  mssplace::NoGradGuard<float> ng(ctx);
  auto x = ctx.input(mssplace::Tensor<float>::full({1, 3, 64, 80}, 0.5f));
  auto d = model.template get<0>().forward(ctx, x);
  if (!(d.shape() == mssplace::Shape{1, 256} && std::isfinite(d.value()[0]))) {
    std::printf("bad descriptor: shape %s, first value %g\n", d.shape().str().c_str(), double(d.value()[0]));
    return 1;
  }
#ifdef MSSPLACE_PREBUILT
  std::printf("ok (prebuilt)\n");
#else
  std::printf("ok (header-only)\n");
#endif
}
