#pragma once
// The float models that mssplace::prebuilt (src/prebuilt/models.cpp) compiles once.
// With MSSPLACE_PREBUILT defined (the CMake target mssplace::prebuilt defines it for
// its consumers), these are explicit instantiation declarations: a translation unit
// that includes the models does not instantiate their constructors and forward passes
// (and the layers, ops and kernels under them) again, it links them from the library.
// Without the macro this header declares nothing and the library stays header-only.
// MSSPLACE_PREBUILT_LIST(X) is the one list both sides read, so they cannot drift.
#include "mssplace/compose/circular_wrap.hpp"
#include "mssplace/compose/named.hpp"
#include "mssplace/compose/rotation_max.hpp"
#include "mssplace/fusion/concat.hpp"
#include "mssplace/models/image_branch.hpp"
#include "mssplace/models/late_fusion.hpp"
#include "mssplace/models/minkloc3d.hpp"
#include "mssplace/models/mssplace.hpp"
#include "mssplace/models/text_model.hpp"
#if defined(MSSPLACE_PREBUILT) || defined(MSSPLACE_PREBUILT_BUILDING)
#include "mssplace/data/kitti.hpp"
#include "mssplace/eval/knn.hpp"
#include "mssplace/text/pca.hpp"
#endif

// Base classes, not the named structs: the derived ones only inherit constructors.
// Three groups, one library source each (src/prebuilt/*.cpp), so the library builds in parallel.
#define MSSPLACE_PREBUILT_IMAGE(X)                                                                      \
  X(ImageBranch<ResNet18FPN<3, 256, float>, GeM<float>, Add<float>>) /* ImageModel<float> */            \
  X(ImageBranch<ResNet18FPN<1, 256, float>, GeM<float>, Add<float>>) /* SemanticModel<float> */        \
  X(ImageBranch<CircularWrap<RotationMax<ResNet18FPN<1, 256, float>>>, GeM<float>, Add<float>>) /* BevModel<float> */
#define MSSPLACE_PREBUILT_CLOUD(X)                                                                      \
  X(CloudModel<MinkFPN<minkloc3dv2_fpn, ECABasicBlock, float>, SparseGeM<float>>) /* MinkLoc3Dv2 */     \
  X(CloudModel<MinkFPN<minkloc3d_fpn, SparseBasicBlock, float>, SparseGeM<float>>) /* MinkLoc3D */
#define MSSPLACE_PREBUILT_FUSION(X)                                                                     \
  X(TextModel<512, 256, float>) /* TextClipBase<float> */                                               \
  X(TextModel<768, 256, float>) /* TextClipLarge<float> */                                              \
  X(TextModel<128, 128, float>) /* TextTfidf<float> */                                                  \
  X(LateFusion<Concat<float>, Named<"image_module", ImageModel<float>>, Named<"cloud_module", MinkLoc3Dv2<float>>>) \
  X(LateFusion<Concat<float>, Named<"image_module", ImageModel<float>>,                                 \
               Named<"semantic_module", SemanticModel<float>>, Named<"cloud_module", MinkLoc3Dv2<float>>>) \
  X(LateFusion<Concat<float>, Named<"image_module", ImageModel<float>>, Named<"cloud_module", MinkLoc3Dv2<float>>, \
               Named<"text_module", TextClipBase<float>>>)                                              \
  X(LateFusion<Concat<float>, Named<"image_module", ImageModel<float>>,                                 \
               Named<"semantic_module", SemanticModel<float>>, Named<"cloud_module", MinkLoc3Dv2<float>>, \
               Named<"text_module", TextClipBase<float>>>)
#define MSSPLACE_PREBUILT_MODELS(X) MSSPLACE_PREBUILT_IMAGE(X) MSSPLACE_PREBUILT_CLOUD(X) MSSPLACE_PREBUILT_FUSION(X)
#define MSSPLACE_EXTERN_TEMPLATE(...) extern template struct __VA_ARGS__;
#define MSSPLACE_INSTANTIATE_TEMPLATE(...) template struct __VA_ARGS__;

// Function templates that non-template code of the umbrella header instantiates in every
// translation unit (eval/frame_protocol.hpp's k-NN, text/pca.hpp's eigen-solver, data/kitti.hpp's
// LU): X(return type, name, parameter types).
#define MSSPLACE_PREBUILT_FUNCTIONS(X)                                                                  \
  X(eval::KnnResult, eval::knn_exact<float>, eval::DescriptorView<float>, eval::DescriptorView<float>, \
    index_t, eval::KnnOptions)                                                                         \
  X(bool, text::detail::top_eigenpairs<double>, Eigen::MatrixXd&, index_t, Eigen::VectorXd&, Eigen::MatrixXd&) \
  X(bool, data::detail::invert_full_piv<Eigen::Matrix4d>, const Eigen::Matrix4d&, Eigen::Matrix4d&)

#define MSSPLACE_EXTERN_FUNCTION(R, F, ...) extern template R F(__VA_ARGS__);
#define MSSPLACE_INSTANTIATE_FUNCTION(R, F, ...) template R F(__VA_ARGS__);

#if defined(MSSPLACE_PREBUILT) && !defined(MSSPLACE_PREBUILT_BUILDING)
namespace mssplace {
MSSPLACE_PREBUILT_MODELS(MSSPLACE_EXTERN_TEMPLATE)
MSSPLACE_PREBUILT_FUNCTIONS(MSSPLACE_EXTERN_FUNCTION)
}  // namespace mssplace
#endif
