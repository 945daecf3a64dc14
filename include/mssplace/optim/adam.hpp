#pragma once
// Adam<T>: torch.optim.Adam (1.13, amsgrad = false) over the trainable
// parameters of any visitable module. Weight decay is coupled L2 (added to the
// gradient, not AdamW). Per parameter, with g = grad + weight_decay * w:
//   m = b1 m + (1 - b1) g,  v = b2 v + (1 - b2) g^2,  t = step count
//   w -= lr / (1 - b1^t) * m / (sqrt(v) / sqrt(1 - b2^t) + eps)
// State (step, exp_avg, exp_avg_sq) is kept in visit_parameters order and
// exposed by name through visit_state for checkpoints.
#include <algorithm>
#include <cmath>
#include <string>
#include <string_view>
#include <vector>

#include "mssplace/core/dispatch.hpp"
#include "mssplace/core/error.hpp"
#include "mssplace/core/parallel.hpp"
#include "mssplace/optim/param_list.hpp"

namespace mssplace::optim {

struct AdamOptions {
  double lr = 1e-3;
  double beta1 = 0.9;
  double beta2 = 0.999;
  double eps = 1e-8;
  double weight_decay = 0.0;
};

template <class T = float>
class Adam {
 public:
  template <class Module>
  explicit Adam(Module& module, AdamOptions o = {}) : opt_(o), params_(trainable_parameters<T>(module)) {
    MSSPLACE_CHECK(o.lr >= 0 && o.eps >= 0 && o.weight_decay >= 0, ValueError, "Adam: lr ", o.lr, ", eps ", o.eps,
                   " and weight_decay ", o.weight_decay, " must be non-negative");
    MSSPLACE_CHECK(o.beta1 >= 0 && o.beta1 < 1 && o.beta2 >= 0 && o.beta2 < 1, ValueError, "Adam: betas (", o.beta1,
                   ", ", o.beta2, ") must be in [0, 1)");
    for (auto& p : params_) {
      exp_avg_.push_back(Tensor<T>(p.param->shape()));
      exp_avg_sq_.push_back(Tensor<T>(p.param->shape()));
    }
  }

  /// One update of every trainable parameter from its current gradient.
  void step() {
    ++step_;
    const double bc1 = 1.0 - std::pow(opt_.beta1, double(step_));
    const double bc2_sqrt = std::sqrt(1.0 - std::pow(opt_.beta2, double(step_)));
    const T step_size = T(opt_.lr / bc1);
    const T b1 = T(opt_.beta1), b2 = T(opt_.beta2), wd = T(opt_.weight_decay), eps = T(opt_.eps);
    const T bc2s = T(bc2_sqrt);
    for (std::size_t i = 0; i < params_.size(); ++i) {
      Param<T>& p = *params_[i].param;
      if (!p.grad.defined()) continue;
      check_shape("Adam", params_[i].name.c_str(), p.grad.shape(), p.value.shape());
      T* w = p.value.data();
      T* m = exp_avg_[i].data();
      T* v = exp_avg_sq_[i].data();
      const T* g = p.grad.data();
      const index_t n = p.value.numel();
      constexpr index_t chunk = 1 << 15;
      parallel_for_isa(0, (n + chunk - 1) / chunk, [&](index_t c) {
        const index_t lo = c * chunk, len = std::min(chunk, n - lo);
        using A = Eigen::Map<Eigen::Array<T, Eigen::Dynamic, 1>>;
        A wa(w + lo, len), ma(m + lo, len), va(v + lo, len);
        Eigen::Map<const Eigen::Array<T, Eigen::Dynamic, 1>> ga(g + lo, len);
        if (wd != T(0)) {
          ma = b1 * ma + (T(1) - b1) * (ga + wd * wa);
          va = b2 * va + (T(1) - b2) * (ga + wd * wa).square();
        } else {
          ma = b1 * ma + (T(1) - b1) * ga;
          va = b2 * va + (T(1) - b2) * ga.square();
        }
        wa -= step_size * ma / (va.sqrt() / bc2s + eps);
      });
    }
  }

  /// Zeroes the gradients of the optimised parameters.
  void zero_grad() {
    for (auto& p : params_) p.param->zero_grad();
  }

  double lr() const { return opt_.lr; }
  void set_lr(double lr) { opt_.lr = lr; }
  const AdamOptions& options() const { return opt_; }
  long step_count() const { return step_; }
  void set_step_count(long s) { step_ = s; }
  const std::vector<NamedParam<T>>& parameters() const { return params_; }

  /// Visits the state as named tensors: v("<param>.exp_avg", Tensor&), v("<param>.exp_avg_sq", Tensor&),
  /// in parameter order. Assigning into the tensors restores a checkpoint (shapes must match).
  template <class V>
  void visit_state(V&& v) {
    for (std::size_t i = 0; i < params_.size(); ++i) {
      v(std::string_view(params_[i].name + ".exp_avg"), exp_avg_[i]);
      v(std::string_view(params_[i].name + ".exp_avg_sq"), exp_avg_sq_[i]);
    }
  }

 private:
  AdamOptions opt_;
  std::vector<NamedParam<T>> params_;
  std::vector<Tensor<T>> exp_avg_, exp_avg_sq_;
  long step_ = 0;
};

}  // namespace mssplace::optim
