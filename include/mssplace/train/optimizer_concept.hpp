#pragma once
// Saving and restoring an Optimizer's state (the concept itself is in
// contracts/metric_learning.hpp). For exact resume, optimisers that expose
// visit_state(v) (named state tensors) and step_count()/set_step_count() get
// their state saved and restored by save_optimizer_state/load_optimizer_state
// (optim::Adam and optim::SGD do).
#include <concepts>
#include <string>

#include "mssplace/contracts/metric_learning.hpp"
#include "mssplace/io/safetensors.hpp"

namespace mssplace {

template <class O>
void save_optimizer_state(O& o, io::SafeTensors& st, const std::string& prefix = "optimizer.") {
  if constexpr (requires { o.visit_state([](std::string_view, auto&) {}); }) {
    o.visit_state([&](std::string_view name, auto& t) { st.put(prefix + std::string(name), t); });
  }
  if constexpr (requires { o.step_count(); }) st.metadata["optimizer_step"] = std::to_string(o.step_count());
}

template <class O>
void load_optimizer_state(O& o, const io::SafeTensors& st, const std::string& prefix = "optimizer.") {
  if constexpr (requires { o.visit_state([](std::string_view, auto&) {}); }) {
    o.visit_state([&](std::string_view name, auto& t) {
      using T = typename std::decay_t<decltype(t)>::scalar_type;
      const std::string key = prefix + std::string(name);
      Tensor<T> v = st.get<T>(key);
      check_shape("load_optimizer_state", key.c_str(), v.shape(), t.shape());
      std::copy_n(v.data(), v.numel(), t.data());
    });
  }
  if constexpr (requires { o.set_step_count(1L); }) {
    auto it = st.metadata.find("optimizer_step");
    MSSPLACE_CHECK(it != st.metadata.end(), IoError, st.source, ": no optimizer_step in the training state");
    o.set_step_count(std::stol(it->second));
  }
}

}  // namespace mssplace
