#pragma once
// Seeded sparse clouds for model tests: B clouds of `per` distinct voxels each, x and y in
// [-half, half), z in [0, depth); coords [N, 4] (batch index first), feats [N, 1] of ones.
// The frozen descriptors depend on the exact draws: keep their order.
#include <array>
#include <cstdint>
#include <mssplace/core/rng.hpp>
#include <mssplace/core/tensor.hpp>
#include <set>
#include <utility>
#include <vector>

namespace testing {

inline std::pair<mssplace::Tensor<std::int32_t>, mssplace::Tensor<float>> sparse_clouds(int B, int per, std::uint64_t seed,
                                                                                       int half, int depth) {
  mssplace::Rng rng(seed);
  std::vector<std::int32_t> c;
  for (int b = 0; b < B; ++b) {
    std::set<std::array<int, 3>> seen;
    while (static_cast<int>(seen.size()) < per) {
      std::array<int, 3> p{int(rng.below(2 * half)) - half, int(rng.below(2 * half)) - half, int(rng.below(depth))};
      if (seen.insert(p).second) c.insert(c.end(), {b, p[0], p[1], p[2]});
    }
  }
  const mssplace::index_t n = mssplace::index_t(B) * per;
  return {mssplace::Tensor<std::int32_t>::from({n, 4}, c), mssplace::Tensor<float>::full({n, 1}, 1.0f)};
}

}  // namespace testing
