// Compile-time probe: the umbrella header, MSSPlaceLIST, and one image-branch eval forward.
#include <cstdio>
#include <mssplace/mssplace.hpp>
int main() {
  mssplace::Rng rng(1);
  mssplace::MSSPlaceLIST<float> model(rng);
  mssplace::Context<float> ctx(mssplace::Mode::eval);
  mssplace::NoGradGuard<float> ng(ctx);
  auto x = ctx.input(mssplace::Tensor<float>::full({1, 3, 64, 80}, 0.5f));
  auto d = model.template get<0>().forward(ctx, x);
  std::printf("%g\n", double(d.value()[0]));
  std::printf("ok\n");
}
