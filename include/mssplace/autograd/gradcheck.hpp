#pragma once
// Public finite-difference gradient checker (the dlib test_layer analogue).
// Runs in double: f maps input Vars (and any Params it uses) to an output of
// any shape; we contract the output with a fixed random tensor R, so every
// element of the vector-Jacobian product is checked, then compare the tape's
// gradients with central differences. It also checks the accumulation
// contract: gradients pre-filled with a value must come back as that value
// plus the gradient (backward adds, never overwrites).
#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "mssplace/autograd/context.hpp"

namespace mssplace {

struct GradcheckOptions {
  double eps = 1e-6;         ///< central-difference step
  double rtol = 1e-6;        ///< relative tolerance
  double atol = 1e-8;        ///< absolute floor (roundoff of the difference quotient)
  index_t max_elems = 4000;  ///< at most this many elements per tensor are probed (evenly spaced)
  Mode mode = Mode::train;
  std::uint64_t seed = 7;    ///< context seed: ops drawing random numbers see the same stream each call
};

struct GradcheckResult {
  bool ok = true;
  double max_abs_error = 0;
  /// |a - n| / max(|a|, |n|) over the probed elements whose scale max(|a|, |n|) is above
  /// rel_floor: at or below it the difference quotient's roundoff alone could reach a tenth of rtol.
  double max_rel_error = 0;
  /// max(atol, 10 * roundoff / rtol), roundoff = eps_machine * sum|out * R| / eps: evaluating the
  /// contraction f = sum(out * R) rounds by about eps_machine * sum|out * R|, and the central
  /// difference (f+ - f-) / (2 eps) divides that by eps (conv2d's k = 7 case
  /// measured a quarter of this estimate, at every scale, with and without FMA).
  double rel_floor = 0;
  index_t checked = 0;
  index_t rel_checked = 0;   ///< probed elements that entered max_rel_error (scale > rel_floor)
  std::string report;        ///< first failures, "input 0 [12]: analytic 1.2 numeric 1.3"
};

using GradcheckFn = std::function<Var<double>(Context<double>&, const std::vector<Var<double>>&)>;

inline GradcheckResult gradcheck(const GradcheckFn& f, std::vector<Tensor<double>> inputs,
                                 std::vector<Param<double>*> params = {}, GradcheckOptions opt = {}) {
  GradcheckResult res;
  Tensor<double> R;  // contraction weights, fixed for all evaluations
  double abs_sum = 0;  // sum|out * R| of the last evaluation (the roundoff scale of f)
  auto eval = [&](bool with_grad, const std::vector<Tensor<double>>* prefill,
                  std::vector<Tensor<double>>* grads_out) -> double {
    Context<double> ctx(opt.mode, opt.seed);
    ctx.set_grad_enabled(with_grad);
    std::vector<Var<double>> xs;
    for (auto& t : inputs) xs.push_back(ctx.input(t, true));
    if (with_grad && prefill) {
      for (std::size_t i = 0; i < xs.size(); ++i) *ctx.grad_sink(xs[i]) = (*prefill)[i].clone();
    }
    Var<double> out = f(ctx, xs);
    if (!R.defined()) {
      Rng rng(12345);
      R = Tensor<double>::empty(out.shape());
      for (index_t i = 0; i < R.numel(); ++i) R[i] = rng.uniform(-1.0, 1.0);
    }
    check_shape("gradcheck", "output", out.shape(), R.shape());
    const double v = (out.value().array() * R.array()).sum();
    abs_sum = (out.value().array() * R.array()).abs().sum();
    if (with_grad) {
      ctx.backward(out, R.clone());
      if (grads_out)
        for (auto& x : xs) grads_out->push_back(x.grad().defined() ? x.grad().clone() : Tensor<double>(x.shape()));
    }
    return v;
  };

  for (auto* p : params) p->grad = Tensor<double>(p->value.shape());
  std::vector<Tensor<double>> analytic;
  eval(true, nullptr, &analytic);
  const double roundoff = std::numeric_limits<double>::epsilon() * abs_sum / opt.eps;
  res.rel_floor = std::max(opt.atol, 10 * roundoff / opt.rtol);
  std::vector<Tensor<double>> param_grads;
  for (auto* p : params) param_grads.push_back(p->grad.clone());

  std::ostringstream rep;
  int failures = 0;
  auto compare = [&](const std::string& what, Tensor<double>& x, const Tensor<double>& g) {
    const index_t n = x.numel();
    const index_t stride = std::max<index_t>(1, n / std::max<index_t>(1, opt.max_elems));
    for (index_t i = 0; i < n; i += stride) {
      const double orig = x[i];
      x[i] = orig + opt.eps;
      const double fp = eval(false, nullptr, nullptr);
      x[i] = orig - opt.eps;
      const double fm = eval(false, nullptr, nullptr);
      x[i] = orig;
      const double num = (fp - fm) / (2 * opt.eps);
      const double ana = g[i];
      const double err = std::abs(ana - num);
      const double scale = std::max(std::abs(ana), std::abs(num));
      res.max_abs_error = std::max(res.max_abs_error, err);
      if (scale > res.rel_floor) {
        res.max_rel_error = std::max(res.max_rel_error, err / scale);
        ++res.rel_checked;
      }
      ++res.checked;
      if (err > opt.rtol * scale + opt.atol) {
        res.ok = false;
        if (failures++ < 8) rep << what << " [" << i << "]: analytic " << ana << " numeric " << num << "\n";
      }
    }
  };
  for (std::size_t k = 0; k < inputs.size(); ++k) compare("input " + std::to_string(k), inputs[k], analytic[k]);
  for (std::size_t k = 0; k < params.size(); ++k) compare("param " + std::to_string(k), params[k]->value, param_grads[k]);

  // Accumulation contract: pre-filled input gradients must be added to.
  std::vector<Tensor<double>> prefill, accumulated;
  for (auto& t : inputs) prefill.push_back(Tensor<double>::full(t.shape(), 0.5));
  eval(true, &prefill, &accumulated);
  for (std::size_t k = 0; k < inputs.size(); ++k) {
    const double d = (accumulated[k].array() - analytic[k].array() - 0.5).abs().maxCoeff();
    if (!(d <= 1e-9 * (1 + analytic[k].array().abs().maxCoeff()))) {
      res.ok = false;
      rep << "input " << k << ": backward overwrote a pre-filled gradient instead of adding (diff " << d << ")\n";
    }
  }
  res.report = rep.str();
  return res;
}

}  // namespace mssplace
