#pragma once
// The published MSSPlace variants (Melekhin et al., arXiv 2407.15663; MSSPlace
// configs/model/mssplace-*.yaml; mssplace-reference.md §1.1): late fusion by
// concatenation of separately built branches, in the order image, semantic, cloud, text.
//   MSSPlaceLI<T>    images + LiDAR                    [image 256 | cloud 256]                 512-D, 5,512,144 params
//   MSSPlaceLIS<T>   + semantic masks                  [image | semantic | cloud]              768-D, 8,354,449
//   MSSPlaceLIT<T>   + text (CLIP ViT-B/32, 512-D)      [image | cloud | text]                  768-D, 5,906,128
//   MSSPlaceLIST<T>  all four                          [image | semantic | cloud | text]      1024-D, 8,748,433
// State-dict prefixes image_module., semantic_module., cloud_module., text_module.
// Inputs: std::tuple of the branch inputs (camera image lists, the sparse LiDAR tensor,
// text embedding lists), in the same order.
#include "mssplace/compose/named.hpp"
#include "mssplace/fusion/concat.hpp"
#include "mssplace/models/image_branch.hpp"
#include "mssplace/models/late_fusion.hpp"
#include "mssplace/models/minkloc3d.hpp"
#include "mssplace/models/text_model.hpp"

namespace mssplace {

template <class T = float>
struct MSSPlaceLI : LateFusion<Concat<T>, Named<"image_module", ImageModel<T>>, Named<"cloud_module", MinkLoc3Dv2<T>>> {
  using LateFusion<Concat<T>, Named<"image_module", ImageModel<T>>,
                   Named<"cloud_module", MinkLoc3Dv2<T>>>::LateFusion;
};

template <class T = float>
struct MSSPlaceLIS : LateFusion<Concat<T>, Named<"image_module", ImageModel<T>>,
                                Named<"semantic_module", SemanticModel<T>>, Named<"cloud_module", MinkLoc3Dv2<T>>> {
  using LateFusion<Concat<T>, Named<"image_module", ImageModel<T>>, Named<"semantic_module", SemanticModel<T>>,
                   Named<"cloud_module", MinkLoc3Dv2<T>>>::LateFusion;
};

template <class T = float>
struct MSSPlaceLIT : LateFusion<Concat<T>, Named<"image_module", ImageModel<T>>, Named<"cloud_module", MinkLoc3Dv2<T>>,
                                Named<"text_module", TextClipBase<T>>> {
  using LateFusion<Concat<T>, Named<"image_module", ImageModel<T>>, Named<"cloud_module", MinkLoc3Dv2<T>>,
                   Named<"text_module", TextClipBase<T>>>::LateFusion;
};

template <class T = float>
struct MSSPlaceLIST
    : LateFusion<Concat<T>, Named<"image_module", ImageModel<T>>, Named<"semantic_module", SemanticModel<T>>,
                 Named<"cloud_module", MinkLoc3Dv2<T>>, Named<"text_module", TextClipBase<T>>> {
  using LateFusion<Concat<T>, Named<"image_module", ImageModel<T>>, Named<"semantic_module", SemanticModel<T>>,
                   Named<"cloud_module", MinkLoc3Dv2<T>>, Named<"text_module", TextClipBase<T>>>::LateFusion;
};

}  // namespace mssplace
