#pragma once
// The Optimizer concept the Trainer needs: an optimiser bound to a model's
// parameters that can step, zero the gradients, change its learning rate
// (the schedule sets it each epoch) and save/restore its state (moments, step
// counts) for exact resume.
#include <concepts>

#include "mssplace/io/safetensors.hpp"

namespace mssplace {

template <class O>
concept Optimizer = requires(O& o, const O& co, double lr, io::SafeTensors& st, const io::SafeTensors& cst) {
  o.step();
  o.zero_grad();
  o.set_lr(lr);
  { co.lr() } -> std::convertible_to<double>;
  co.save_state(st);
  o.load_state(cst);
};

}  // namespace mssplace
