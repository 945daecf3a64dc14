#pragma once
// The raw-pixel reference descriptor of BEV images: the image averaged over block x block
// pixels (151 x 151 with block 4 -> 37 x 37, the partial last row and column dropped),
// flattened and L2-normalised. It learns nothing, so a trained model that does not beat it
// clearly has not learned (issue 14: 0.72 / 0.79 / 0.95 Recall@1 on KITTI 02 / 05 / 06).
#include <cmath>
#include <vector>

#include "mssplace/data/kitti_bev.hpp"

namespace mssplace {

/// [N, (H / block) * (W / block)] descriptors, one row per image (all images the same size).
inline Tensor<float> raw_pixel_descriptors(const std::vector<data::Image8>& images, int block = 4) {
  MSSPLACE_CHECK(!images.empty(), ValueError, "raw_pixel_descriptors: no images");
  const index_t dim = data::bev_to_tensor(images[0], block).numel();
  for (std::size_t i = 0; i < images.size(); ++i)  // checked before the parallel loop (no throw inside it)
    MSSPLACE_CHECK(images[i].width == images[0].width && images[i].height == images[0].height &&
                       images[i].channels == 1, ShapeError, "raw_pixel_descriptors: image ", i, " is ",
                   images[i].width, "x", images[i].height, "x", images[i].channels, ", the first is ",
                   images[0].width, "x", images[0].height, "x1");
  Tensor<float> out({static_cast<index_t>(images.size()), dim});
  parallel_for(0, static_cast<index_t>(images.size()), [&](index_t i) {
    const Tensor<float> t = data::bev_to_tensor(images[static_cast<std::size_t>(i)], block);
    double n2 = 0;
    for (index_t k = 0; k < dim; ++k) n2 += double(t[k]) * t[k];
    const float inv = n2 > 0 ? static_cast<float>(1.0 / std::sqrt(n2)) : 0.0f;
    for (index_t k = 0; k < dim; ++k) out.at(i, k) = t[k] * inv;
  }, 64);
  return out;
}

}  // namespace mssplace
