#pragma once
// SGD<T>: torch.optim.SGD (1.13) over the trainable parameters of any
// visitable module. With g = grad + weight_decay * w:
//   momentum = 0:  w -= lr g
//   otherwise:     buf = g (first step) or momentum buf + (1 - dampening) g;
//                  d = nesterov ? g + momentum buf : buf;  w -= lr d
// Buffers are skipped. Momentum buffers are exposed by name via visit_state.
#include <algorithm>
#include <string>
#include <string_view>
#include <vector>

#include "mssplace/core/dispatch.hpp"
#include "mssplace/core/error.hpp"
#include "mssplace/core/parallel.hpp"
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
    if (o.momentum != 0)
      for (auto& p : params_) momentum_buffer_.push_back(Tensor<T>(p.param->shape()));
  }

  void step() {
    ++step_;
    const T lr = T(opt_.lr), mom = T(opt_.momentum), damp = T(opt_.dampening), wd = T(opt_.weight_decay);
    for (std::size_t i = 0; i < params_.size(); ++i) {
      Param<T>& p = *params_[i].param;
      if (!p.grad.defined()) continue;
      check_shape("SGD", params_[i].name.c_str(), p.grad.shape(), p.value.shape());
      T* w = p.value.data();
      const T* g = p.grad.data();
      const index_t n = p.value.numel();
      T* buf = mom != T(0) ? momentum_buffer_[i].data() : nullptr;
      const bool first = step_ == 1;  // torch: buf = d when the buffer is created
      constexpr index_t chunk = 1 << 15;
      parallel_for_isa(0, (n + chunk - 1) / chunk, [&](index_t c) {
        const index_t lo = c * chunk, hi = std::min(n, lo + chunk);
        for (index_t j = lo; j < hi; ++j) {
          T d = g[j] + wd * w[j];
          if (buf) {
            buf[j] = first ? d : mom * buf[j] + (T(1) - damp) * d;
            d = opt_.nesterov ? d + mom * buf[j] : buf[j];
          }
          w[j] -= lr * d;
        }
      });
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

  void set_step_count(long s) { step_ = s; }

  /// v("<param>.momentum_buffer", Tensor&) per parameter when momentum != 0 (restore them together
  /// with set_step_count: the first step initialises the buffers).
  template <class V>
  void visit_state(V&& v) {
    for (std::size_t i = 0; i < momentum_buffer_.size(); ++i)
      v(std::string_view(params_[i].name + ".momentum_buffer"), momentum_buffer_[i]);
  }

 private:
  SGDOptions opt_;
  std::vector<NamedParam<T>> params_;
  std::vector<Tensor<T>> momentum_buffer_;
  long step_ = 0;
};

}  // namespace mssplace::optim
