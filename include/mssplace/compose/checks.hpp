#pragma once
// Compile-time checks shared by the combinators. Each check is a class
// template whose arguments carry the numbers (link index, channel counts) so
// the compiler's "required from" line prints them, e.g.
//   mssplace::detail::check_link<1, 128, 64>: layer 1 gives 128 channels, layer 2 wants 64.
// Every message ends with what to do about it.
#include <cstddef>
#include <type_traits>

#include "mssplace/contracts/layer.hpp"

namespace mssplace::detail {

/// Layer I of a Sequential must satisfy Layer (one assertion per missing requirement).
template <std::size_t I, class L>
struct check_layer {
  static_assert(HasInputType<L>,
                "Sequential: layer I is not a Layer: it has no input_type; add `using input_type = Var<T>;` "
                "(or the value type its forward takes)");
  static_assert(HasOutputType<L>,
                "Sequential: layer I is not a Layer: it has no output_type; add `using output_type = Var<T>;`");
  static_assert(!HasInputType<L> || !HasOutputType<L> || HasForward<L>,
                "Sequential: layer I is not a Layer: it has no `output_type forward(Context<T>&, const input_type&)`; "
                "add it (build it from ops:: calls)");
  static constexpr bool value = Layer<L>;
};

/// Adjacent layers must agree on the value type (dense vs sparse, scalar type).
template <std::size_t I, class Out, class In>
struct check_type_link {
  static_assert(std::is_same_v<Out, In>,
                "Sequential: the output_type of layer I must equal the input_type of layer I+1 (a kind mismatch, "
                "e.g. a dense Var fed to a sparse layer, or float vs double); convert explicitly between them");
  static constexpr bool value = std::is_same_v<Out, In>;
};

/// Static channel counts of adjacent layers must agree.
template <std::size_t I, int Out, int In>
struct check_link {
  static_assert(Out == In,
                "Sequential: the out_channels of layer I must equal the in_channels of layer I+1; insert a 1x1 "
                "Conv2d or fix the channel count");
  static constexpr bool value = Out == In;
};

/// Residual: main path and shortcut must produce the same channel count.
template <int MainOut, int ShortcutOut>
struct check_residual_channels {
  static_assert(MainOut == ShortcutOut,
                "Residual: the main path's out_channels must equal the shortcut's out_channels; give the shortcut a "
                "1x1 Conv2d projection (Residual<Main, Sequential<Conv2d<Cin, Cout>, BatchNorm2d<Cout>>>)");
  static constexpr bool value = MainOut == ShortcutOut;
};

/// Parallel: branch I must take the same input as branch 0.
template <std::size_t I, class In0, class InI>
struct check_branch_input {
  static_assert(std::is_same_v<In0, InI>,
                "Parallel: branch I must take the same input_type as branch 0 (every branch sees the same input)");
  static constexpr bool value = std::is_same_v<In0, InI>;
};
template <std::size_t I, class Out0, class OutI>
struct check_branch_output {
  static_assert(std::is_same_v<Out0, OutI>,
                "Parallel: branch I must return the same output_type as branch 0 so the fusion can combine them");
  static constexpr bool value = std::is_same_v<Out0, OutI>;
};

/// Repeat<N, Block> with N > 1 chains Block into itself: in_channels must equal out_channels.
template <int In, int Out>
struct check_repeat_channels {
  static_assert(In == Out,
                "Repeat: a block repeated more than once must keep its channel count (in_channels == out_channels); "
                "put the channel-changing block before the Repeat");
  static constexpr bool value = In == Out;
};

/// Base that declares static in_channels/out_channels only when both are known.
template <int In, int Out>
struct channel_info {
  static constexpr int in_channels = In;
  static constexpr int out_channels = Out;
};
template <int In>
struct channel_info<In, -1> {};
template <int Out>
  requires(Out != -1)
struct channel_info<-1, Out> {};

}  // namespace mssplace::detail
