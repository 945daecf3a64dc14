#pragma once
// Named<"conv1", L>: the layer L under a fixed state-dict name inside a
// composite (Sequential, Residual, Parallel), like nn.Sequential(OrderedDict)
// or a named attribute of an nn.Module. Unnamed children are "0", "1", ...
// Named inherits from L (not an alias), so it is a layer exactly when L is.
#include <cstddef>
#include <string>
#include <string_view>
#include <utility>

namespace mssplace {

/// A string literal usable as a template argument: Named<"layer1", ...>.
template <std::size_t N>
struct FixedString {
  char value[N]{};
  constexpr FixedString(const char (&s)[N]) {  // NOLINT: implicit by design
    for (std::size_t i = 0; i < N; ++i) value[i] = s[i];
  }
  constexpr std::string_view view() const { return {value, N - 1}; }
};

template <FixedString Name, class L>
struct Named : L {
  using layer_type = L;
  static constexpr std::string_view layer_name = Name.view();
  using L::L;
  explicit Named(L layer) : L(std::move(layer)) {}
};

namespace detail {
/// The state-dict name of child I: its Named name, else the decimal index.
template <std::size_t I, class L>
std::string child_name() {
  if constexpr (requires { L::layer_name; })
    return std::string(L::layer_name);
  else
    return std::to_string(I);
}
/// Name of a fixed-role child (Residual's shortcut, Parallel's fusion): Named name or the role.
template <class L>
std::string role_name(std::string_view role) {
  if constexpr (requires { L::layer_name; })
    return std::string(L::layer_name);
  else
    return std::string(role);
}
}  // namespace detail

}  // namespace mssplace
