// Worked example for docs/architecture.md: adding an op and a layer.
//   1. an op with a hand-written backward (ops are the only place backward lives),
//   2. its finite-difference check in double (mssplace::gradcheck),
//   3. a layer that owns a parameter and calls the op (forward only),
//   4. the layer composed in a Sequential and trained with Adam.
// Run: example_custom_layer [--smoke]   (--smoke: fewer training steps, used by ctest)
#include <cmath>
#include <cstdio>
#include <cstring>
#include <mssplace/autograd/gradcheck.hpp>
#include <mssplace/compose/sequential.hpp>
#include <mssplace/contracts/layer.hpp>
#include <mssplace/layers/linear.hpp>
#include <mssplace/ops/elementwise.hpp>
#include <mssplace/optim/adam.hpp>

namespace ms = mssplace;

// ---- 1. the op -----------------------------------------------------------------
namespace example::ops {

/// swish(x; beta) = x * sigmoid(beta x), beta a learnable scalar [1] (Ramachandran et al.).
/// Backward, with s = sigmoid(beta x) and ds/dz = s (1 - s):
///   dy/dx    = s + beta x s (1 - s)
///   dy/dbeta = x^2 s (1 - s)              (summed over all elements: beta is shared)
/// Both terms are ADDED into the gradient sinks (the tape's contract).
template <class T>
ms::Var<T> swish(const ms::Var<T>& x, const ms::Var<T>& beta) {
  ms::check_shape("swish", "beta", beta.shape(), ms::Shape{1});
  auto& ctx = x.context();
  const ms::Tensor<T> xv = x.value();
  const T b = beta.value()[0];
  ms::Tensor<T> s = ms::Tensor<T>::empty(xv.shape());
  ms::Tensor<T> y = ms::Tensor<T>::empty(xv.shape());
  for (ms::index_t i = 0; i < xv.numel(); ++i) {
    s[i] = T(1) / (T(1) + std::exp(-b * xv[i]));
    y[i] = xv[i] * s[i];
  }
  return ctx.record("swish", std::move(y), {x, beta}, [x, beta, xv, s, b](ms::Context<T>& c, const ms::Tensor<T>& g) {
    if (auto* gx = c.grad_sink(x))
      for (ms::index_t i = 0; i < xv.numel(); ++i) (*gx)[i] += g[i] * (s[i] + b * xv[i] * s[i] * (T(1) - s[i]));
    if (auto* gb = c.grad_sink(beta)) {
      T acc = 0;
      for (ms::index_t i = 0; i < xv.numel(); ++i) acc += g[i] * xv[i] * xv[i] * s[i] * (T(1) - s[i]);
      (*gb)[0] += acc;
    }
  });
}

}  // namespace example::ops

// ---- 3. the layer ----------------------------------------------------------------
namespace example {

/// Swish<T>: channel-agnostic activation with one learnable parameter "beta" (init 1).
template <class T = float>
struct Swish {
  using scalar_type = T;
  using input_type = ms::Var<T>;
  using output_type = ms::Var<T>;
  struct Options {
    double beta = 1.0;
  };
  explicit Swish(ms::Rng&, Options o = {}) : beta(ms::Shape{1}) { beta.value[0] = T(o.beta); }

  output_type forward(ms::Context<T>& ctx, const input_type& x) { return ops::swish(x, ctx.param(beta)); }

  template <class V>
  void visit_parameters(V& v) {
    v(std::string_view("beta"), beta);
  }

  ms::Param<T> beta;
};

static_assert(ms::Layer<Swish<>> && !ms::ChannelLayer<Swish<>> && ms::HasParameters<Swish<>>);

}  // namespace example

int main(int argc, char** argv) {
  const bool smoke = argc > 1 && std::strcmp(argv[1], "--smoke") == 0;

  // ---- 2. gradient check of the op, in double ------------------------------------
  ms::Param<double> beta(ms::Shape{1});
  beta.value[0] = 0.7;
  ms::Rng data(1);
  ms::Tensor<double> x0 = ms::Tensor<double>::empty({3, 5});
  for (ms::index_t i = 0; i < x0.numel(); ++i) x0[i] = data.uniform(-2, 2);
  auto check = ms::gradcheck(
      [&](ms::Context<double>& ctx, const std::vector<ms::Var<double>>& v) {
        return example::ops::swish(v[0], ctx.param(beta));
      },
      {x0}, {&beta});
  std::printf("gradcheck swish: %s (max rel error %.2e over %lld elements)\n", check.ok ? "ok" : "FAILED",
              check.max_rel_error, static_cast<long long>(check.checked));
  if (!check.ok) {
    std::printf("%s", check.report.c_str());
    return 1;
  }

  // ---- 4. compose and train: fit y = sin(3x) on [-1, 1] -----------------------------
  using Net = ms::Sequential<ms::Linear<1, 32>, example::Swish<>, ms::Linear<32, 1>>;
  ms::Rng rng(0);
  Net net(rng, {}, {.beta = 1.0}, {});
  for (auto& [name, p] : ms::named_parameters<float>(net)) std::printf("  %-10s %s\n", name.c_str(), p->shape().str().c_str());

  const ms::index_t n = 64;
  ms::Tensor<float> x = ms::Tensor<float>::empty({n, 1}), t = ms::Tensor<float>::empty({n, 1});
  for (ms::index_t i = 0; i < n; ++i) {
    x[i] = -1.0f + 2.0f * float(i) / float(n - 1);
    t[i] = std::sin(3.0f * x[i]);
  }
  ms::optim::Adam<float> adam(net, {.lr = 1e-2});
  const int steps = smoke ? 200 : 2000;
  double first = 0, last = 0;
  for (int step = 0; step <= steps; ++step) {
    ms::Context<float> ctx(ms::Mode::train);
    auto d = ms::ops::sub(net.forward(ctx, ctx.input(x)), ctx.input(t));
    auto loss = ms::ops::mean_all(ms::ops::mul(d, d));
    if (step == 0) first = loss.item();
    last = loss.item();
    if (step == steps) break;
    adam.zero_grad();
    ctx.backward(loss);
    adam.step();
  }
  std::printf("mse %.4f -> %.4f after %d Adam steps, learnt beta %.3f\n", first, last, steps,
              double(net.get<1>().beta.value[0]));
  return last < 0.5 * first ? 0 : 1;
}
