#pragma once
// The trainable parameters of a module, in visit_parameters order with their
// state-dict names: what an optimizer iterates over (buffers are skipped).
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "mssplace/autograd/param.hpp"

namespace mssplace::optim {

template <class T>
struct NamedParam {
  std::string name;
  Param<T>* param;
};

/// Trainable parameters of module, in visit order (the order PyTorch's parameters() gives).
template <class T, class Module>
std::vector<NamedParam<T>> trainable_parameters(Module& module) {
  std::vector<NamedParam<T>> out;
  auto collect = [&](std::string_view name, Param<T>& p) {
    if (p.trainable) out.push_back({std::string(name), &p});
  };
  visit_parameters(module, collect);
  return out;
}

}  // namespace mssplace::optim
