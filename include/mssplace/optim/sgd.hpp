#pragma once
// SGD<T>: torch.optim.SGD (1.13) over the trainable parameters of any
// visitable module. With g = grad + weight_decay * w:
//   momentum = 0:  w -= lr g
//   otherwise:     buf = g (first step) or momentum buf + (1 - dampening) g;
//                  d = nesterov ? g + momentum buf : buf;  w -= lr d
// Buffers are skipped. Momentum buffers are exposed by name via visit_state.
#include <string>
#include <string_view>
#include <vector>

#include "mssplace/core/error.hpp"
#include "mssplace/optim/param_list.hpp"

namespace mssplace::optim {

struct SGDOptions {
  double lr = 1e-2;
  double momentum = 0.0;
  double dampening = 0.0;
  double weight_decay = 0.0;
  bool nesterov = false;
};

template <class T = float>
class SGD {
 public:
  template <class Module>
  explicit SGD(Module& module, SGDOptions o = {}) : opt_(o), params_(trainable_parameters<T>(module)) {
    MSSPLACE_CHECK(o.lr >= 0 && o.momentum >= 0 && o.weight_decay >= 0, ValueError, "SGD: lr ", o.lr, ", momentum ",
                   o.momentum, " and weight_decay ", o.weight_decay, " must be non-negative");
    MSSPLACE_CHECK(!o.nesterov || (o.momentum > 0 && o.dampening == 0), ValueError,
                   "SGD: nesterov needs momentum > 0 and dampening 0");
    momentum_buffer_.resize(params_.size());
  }

  void step() {
    ++step_;
    const T lr = T(opt_.lr), mom = T(opt_.momentum), damp = T(opt_.dampening), wd = T(opt_.weight_decay);
    for (std::size_t i = 0; i < params_.size(); ++i) {
      Param<T>& p = *params_[i].param;
      if (!p.grad.defined()) continue;
      check_shape("SGD", params_[i].name.c_str(), p.grad.shape(), p.value.shape());
      Tensor<T> d = p.grad.clone();
      if (wd != T(0)) d.array() += wd * p.value.array();
      if (mom != T(0)) {
        Tensor<T>& buf = momentum_buffer_[i];
        if (!buf.defined()) {
          buf = d.clone();
        } else {
          buf.array() = mom * buf.array() + (T(1) - damp) * d.array();
        }
        if (opt_.nesterov)
          d.array() += mom * buf.array();
        else
          d = buf;
      }
      p.value.array() -= lr * d.array();
    }
  }

  void zero_grad() {
    for (auto& p : params_) p.param->zero_grad();
  }

  double lr() const { return opt_.lr; }
  void set_lr(double lr) { opt_.lr = lr; }
  const SGDOptions& options() const { return opt_; }
  long step_count() const { return step_; }
  const std::vector<NamedParam<T>>& parameters() const { return params_; }

  /// v("<param>.momentum_buffer", Tensor&) for every buffer created so far.
  template <class V>
  void visit_state(V&& v) {
    for (std::size_t i = 0; i < params_.size(); ++i)
      if (momentum_buffer_[i].defined()) v(std::string_view(params_[i].name + ".momentum_buffer"), momentum_buffer_[i]);
  }

 private:
  SGDOptions opt_;
  std::vector<NamedParam<T>> params_;
  std::vector<Tensor<T>> momentum_buffer_;
  long step_ = 0;
};

}  // namespace mssplace::optim
