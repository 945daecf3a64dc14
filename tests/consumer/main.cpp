// A tiny consumer of the installed package: builds and runs a Linear layer.
#include <iostream>
#include <mssplace/mssplace.hpp>
int main() {
  mssplace::Context<float> ctx(mssplace::Mode::eval);
  auto x = ctx.input(mssplace::Tensor<float>::full({2, 3}, 1.0f));
  auto w = ctx.input(mssplace::Tensor<float>::full({4, 3}, 0.5f));
  auto y = mssplace::ops::linear(x, w);
  if (y.shape() == mssplace::Shape{2, 4} && y.value()[0] == 1.5f) std::cout << "consumer ok\n";
  return 0;
}
