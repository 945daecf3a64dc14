#pragma once
// Repeat<N, Block>: N copies of Block applied in order, stored as a
// std::array (one type for any N, no nesting). Copies are initialised one
// after another from the same Rng, so each gets its own weights. Names are
// "0" .. "N-1" like nn.Sequential (torchvision's layer1.0, layer1.1, ...).
#include <array>
#include <cstddef>
#include <string>
#include <utility>

#include "mssplace/compose/checks.hpp"
#include "mssplace/contracts/layer.hpp"

namespace mssplace {

namespace detail {
template <std::size_t N, class Block>
constexpr bool repeat_checks() {
  static_assert(N > 0, "Repeat: N must be at least 1");
  constexpr bool layer = check_layer<0, Block>::value;
  if constexpr (layer && N > 1) {
    static_assert(std::is_same_v<typename Block::input_type, typename Block::output_type>,
                  "Repeat: a block repeated more than once must return its own input_type");
    if constexpr (ChannelLayer<Block>) return check_repeat_channels<Block::in_channels, Block::out_channels>::value;
  }
  return layer;
}
}  // namespace detail

template <std::size_t N, class Block>
struct Repeat : detail::channel_info<in_channels_of<Block>(), out_channels_of<Block>()> {
  static_assert(detail::repeat_checks<N, Block>(), "Repeat: see the error above");
  using scalar_type = scalar_of_t<Block>;
  using input_type = typename Block::input_type;
  using output_type = typename Block::output_type;
  using value_type = Block;
  using Options = options_of_t<Block>;  ///< shared by every copy

  explicit Repeat(Rng& rng, const options_of_t<Block>& o = {}) : blocks(make(rng, o, std::make_index_sequence<N>{})) {}

  output_type forward(Context<scalar_type>& ctx, const input_type& x) {
    output_type y = blocks[0].forward(ctx, x);
    for (std::size_t i = 1; i < N; ++i) y = blocks[i].forward(ctx, y);
    return y;
  }

  template <class V>
  void visit_parameters(V& v) {
    for (std::size_t i = 0; i < N; ++i) visit_child(v, std::to_string(i), blocks[i]);
  }

  static constexpr std::size_t size() { return N; }
  Block& operator[](std::size_t i) { return blocks[i]; }
  const Block& operator[](std::size_t i) const { return blocks[i]; }
  auto begin() { return blocks.begin(); }
  auto end() { return blocks.end(); }
  auto begin() const { return blocks.begin(); }
  auto end() const { return blocks.end(); }

  std::array<Block, N> blocks;

 private:
  template <std::size_t... Is>
  static std::array<Block, N> make(Rng& rng, const options_of_t<Block>& o, std::index_sequence<Is...>) {
    return {{((void)Is, make_layer<Block>(rng, o))...}};
  }
};

}  // namespace mssplace
