#pragma once
// CloudModel<Backbone, Head>: OPR's CloudModel (backbone then head, names
// "backbone.*" and "head.*"): a sparse tensor batch -> descriptors [B, D].
//   MinkLoc3Dv2<T> = CloudModel<MinkFPN<minkloc3dv2_fpn, ECABasicBlock>, SparseGeM>
//                    MSSPlace's cloud branch, 2,663,567 parameters (reference §1.4).
//   MinkLoc3D<T>   = CloudModel<MinkFPN<minkloc3d_fpn, SparseBasicBlock>, SparseGeM>
// Other variants (planes, layers, blocks, head) are one type away.
#include "mssplace/layers/sparse_gem.hpp"
#include "mssplace/models/minkfpn.hpp"

namespace mssplace {

template <class Backbone, class Head>
struct CloudModel {
  using scalar_type = typename Backbone::scalar_type;
  using T = scalar_type;
  using input_type = typename Backbone::input_type;
  using output_type = typename Head::output_type;
  struct Options {
    typename Backbone::Options backbone{};
    typename Head::Options head{};
  };

  // Out of the class (not inline), so MSSPLACE_PREBUILT can take the float models from the library.
  explicit CloudModel(Rng& rng, Options o = {});

  output_type forward(Context<T>& ctx, const input_type& x);

  template <class V>
  void visit_parameters(V& v) {
    visit_child(v, "backbone", backbone);
    visit_child(v, "head", head);
  }

  Backbone backbone;
  Head head;
};

template <class Backbone, class Head>
CloudModel<Backbone, Head>::CloudModel(Rng& rng, Options o) : backbone(rng, o.backbone), head(rng, o.head) {}

template <class Backbone, class Head>
auto CloudModel<Backbone, Head>::forward(Context<T>& ctx, const input_type& x) -> output_type {
  return head.forward(ctx, backbone.forward(ctx, x));
}

template <class T = float>
struct MinkLoc3Dv2 : CloudModel<MinkFPN<minkloc3dv2_fpn, ECABasicBlock, T>, SparseGeM<T>> {
  using CloudModel<MinkFPN<minkloc3dv2_fpn, ECABasicBlock, T>, SparseGeM<T>>::CloudModel;
};

template <class T = float>
struct MinkLoc3D : CloudModel<MinkFPN<minkloc3d_fpn, SparseBasicBlock, T>, SparseGeM<T>> {
  using CloudModel<MinkFPN<minkloc3d_fpn, SparseBasicBlock, T>, SparseGeM<T>>::CloudModel;
};

}  // namespace mssplace
