#pragma once
// State dicts: every Param of a visitable module (anything with
// visit_parameters(V&), see autograd/param.hpp) saved to / loaded from
// SafeTensors under its PyTorch state-dict name ("backbone.resnet_fe.1.running_mean").
// Loading is strict: every parameter must be present with the exact shape and
// a floating dtype (F32 or F64, converted to the module's scalar), and no key
// may be left over; all missing, unexpected and mismatched keys are reported
// in one IoError. BatchNorm's `num_batches_tracked` (I64 scalar) is ignored
// on both sides, whether present or not (mssplace does not use it: momentum is
// fixed); saving writes whatever the module visits.
#include <cstring>
#include <set>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include "mssplace/autograd/param.hpp"
#include "mssplace/io/safetensors.hpp"

namespace mssplace::io {

struct StateDictOptions {
  /// Keys in the file are prefix + parameter name ("image_module." loads one branch
  /// of a late-fusion file). Keys that do not start with the prefix are not looked at.
  std::string prefix{};
  /// Accept keys under the prefix that match no parameter (e.g. torchvision's layer4/fc
  /// when loading an ImageNet trunk).
  bool allow_unexpected = false;
  /// Leave parameters the file lacks untouched (e.g. a fresh lateral conv and GeM p).
  bool allow_missing = false;
};

/// What a load found; load_state_dict throws unless it is clean (per the options).
struct StateDictReport {
  std::vector<std::string> loaded, missing, unexpected, mismatched;
  bool ok() const { return missing.empty() && unexpected.empty() && mismatched.empty(); }
};

namespace detail {
inline bool ignored_key(std::string_view key) {
  constexpr std::string_view nbt = "num_batches_tracked";
  return key.size() >= nbt.size() && key.substr(key.size() - nbt.size()) == nbt;
}
inline void list_keys(std::ostringstream& os, const char* what, const std::vector<std::string>& keys) {
  if (keys.empty()) return;
  os << "; " << keys.size() << ' ' << what << ": ";
  for (std::size_t i = 0; i < keys.size(); ++i) os << (i ? ", " : "") << keys[i];
}
}  // namespace detail

/// Checks `st` against the module's parameters without changing anything.
template <class M>
StateDictReport check_state_dict(M& module, const SafeTensors& st, const StateDictOptions& o = {}) {
  StateDictReport r;
  std::set<std::string> seen;
  auto visit = [&](std::string_view name, auto& p) {
    const std::string key = o.prefix + std::string(name);
    if (detail::ignored_key(key)) return;
    seen.insert(key);
    auto it = st.tensors.find(key);
    if (it == st.tensors.end()) {
      r.missing.push_back(key);
      return;
    }
    const TensorEntry& e = it->second;
    if (!(e.shape == p.value.shape())) {
      r.mismatched.push_back(key + " has shape " + e.shape.str() + ", expected " + p.value.shape().str());
    } else if (e.dtype != DType::F32 && e.dtype != DType::F64) {
      r.mismatched.push_back(key + " has dtype " + dtype_name(e.dtype) + ", expected F32 or F64");
    } else {
      r.loaded.push_back(key);
    }
  };
  visit_parameters(module, visit);
  for (const auto& [key, e] : st.tensors) {
    if (key.compare(0, o.prefix.size(), o.prefix) != 0 || seen.count(key) || detail::ignored_key(key)) continue;
    r.unexpected.push_back(key);
  }
  return r;
}

/// Copies the file's values into the module's parameters and buffers (in place: tensors
/// that share a Param's storage see the new values). Throws IoError listing every
/// missing, unexpected and mismatched key at once; on error nothing is modified.
template <class M>
StateDictReport load_state_dict(M& module, const SafeTensors& st, const StateDictOptions& o = {}) {
  StateDictReport r = check_state_dict(module, st, o);
  const bool bad = !r.mismatched.empty() || (!o.allow_missing && !r.missing.empty()) ||
                   (!o.allow_unexpected && !r.unexpected.empty());
  if (bad) {
    std::ostringstream os;
    os << st.source << ": state dict does not match the model";
    if (!o.prefix.empty()) os << " (prefix '" << o.prefix << "')";
    if (!o.allow_missing) detail::list_keys(os, "missing keys", r.missing);
    if (!o.allow_unexpected) detail::list_keys(os, "unexpected keys", r.unexpected);
    detail::list_keys(os, "mismatched", r.mismatched);
    throw IoError(os.str());
  }
  auto assign = [&](std::string_view name, auto& p) {
    using T = typename std::decay_t<decltype(p)>::scalar_type;
    if (detail::ignored_key(name)) return;
    auto it = st.tensors.find(o.prefix + std::string(name));
    if (it == st.tensors.end()) return;  // allowed missing
    Tensor<T> v = it->second.template tensor<T>();
    if (!p.value.defined()) p.value = Tensor<T>::empty(v.shape());
    if (v.numel()) std::memcpy(p.value.data(), v.data(), static_cast<std::size_t>(v.numel()) * sizeof(T));
  };
  visit_parameters(module, assign);
  return r;
}

/// Loads a file (see load_state_dict).
template <class M>
StateDictReport load_state_dict(M& module, const std::string& path, const StateDictOptions& o = {}) {
  return load_state_dict(module, SafeTensors::load(path), o);
}

/// Every parameter and buffer under prefix + name, in the module's scalar type.
template <class M>
void add_state_dict(SafeTensors& st, M& module, const std::string& prefix = "") {
  auto put = [&](std::string_view name, auto& p) {
    const std::string key = prefix + std::string(name);
    MSSPLACE_CHECK(!st.contains(key), ValueError, "state_dict: duplicate parameter name '", key, "'");
    st.put(key, p.value);
  };
  visit_parameters(module, put);
}

template <class M>
SafeTensors state_dict(M& module, const std::string& prefix = "") {
  SafeTensors st;
  add_state_dict(st, module, prefix);
  return st;
}

/// Writes the module's state dict atomically.
template <class M>
void save_state_dict(M& module, const std::string& path, const std::string& prefix = "") {
  state_dict(module, prefix).save(path);
}

}  // namespace mssplace::io
