#pragma once
// Neighbour lookup over a whole split with a KD-tree (nanoflann): for every
// place, the sorted indices of its positives (0 < d < 10 m) and of its
// non-negatives (d < 50 m). 100,000+ places take seconds, not minutes, where a
// dense N x N distance matrix would take minutes and tens of GiB.
#include <nanoflann.hpp>
#include <algorithm>
#include <cmath>
#include <memory>
#include <vector>

#include "mssplace/core/parallel.hpp"
#include "mssplace/mining/masks.hpp"

namespace mssplace {

class NeighbourIndex {
 public:
  NeighbourIndex() = default;
  explicit NeighbourIndex(std::vector<Position> positions, MaskOptions opt = {})
      : pos_(std::move(positions)), opt_(opt), adaptor_{&pos_},
        tree_(std::make_unique<Tree>(2, adaptor_, nanoflann::KDTreeSingleIndexAdaptorParams(16))) {
    for (std::size_t i = 0; i < pos_.size(); ++i)
      MSSPLACE_CHECK(std::isfinite(pos_[i].northing) && std::isfinite(pos_[i].easting), ValueError,
                     "NeighbourIndex: position of row ", i, " is not finite");
    tree_->buildIndex();
    positives_.resize(pos_.size());
    non_negatives_.resize(pos_.size());
    parallel_for(0, static_cast<index_t>(pos_.size()), [&](index_t i) {
      positives_[static_cast<std::size_t>(i)] = within(i, opt_.positive_distance, true);
      non_negatives_[static_cast<std::size_t>(i)] = within(i, opt_.negative_distance, false);
    }, 256);
  }
  NeighbourIndex(NeighbourIndex&&) = delete;  // the tree points into pos_

  std::size_t size() const { return pos_.size(); }
  const std::vector<Position>& positions() const { return pos_; }
  /// Sorted indices j with 0 < d(i, j) < 10 m.
  const std::vector<index_t>& positives(index_t i) const { return positives_[static_cast<std::size_t>(i)]; }
  /// Sorted indices j with d(i, j) < 50 m (self included): everything that is not a negative.
  const std::vector<index_t>& non_negatives(index_t i) const { return non_negatives_[static_cast<std::size_t>(i)]; }

 private:
  struct Adaptor {
    const std::vector<Position>* p;
    std::size_t kdtree_get_point_count() const { return p->size(); }
    double kdtree_get_pt(std::size_t i, std::size_t d) const { return d == 0 ? (*p)[i].northing : (*p)[i].easting; }
    template <class B>
    bool kdtree_get_bbox(B&) const {
      return false;
    }
  };
  using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, Adaptor>, Adaptor, 2,
                                                   std::size_t>;

  // Strict d < r (and d > 0 for positives), decided in double after a slightly
  // wider KD-tree radius query, so the tree's own boundary rule never matters.
  std::vector<index_t> within(index_t i, double r, bool exclude_zero) const {
    const double q[2] = {pos_[static_cast<std::size_t>(i)].northing, pos_[static_cast<std::size_t>(i)].easting};
    std::vector<std::pair<std::size_t, double>> found;
    const double rr = r * (1 + 1e-9) + 1e-9;
    tree_->radiusSearch(q, rr * rr, found, nanoflann::SearchParams(32, 0.0f, false));
    std::vector<index_t> out;
    for (const auto& f : found) {
      const double d = geo_distance(pos_[static_cast<std::size_t>(i)], pos_[f.first]);
      if (d < r && (!exclude_zero || d > 0)) out.push_back(static_cast<index_t>(f.first));
    }
    std::sort(out.begin(), out.end());
    return out;
  }

  std::vector<Position> pos_;
  MaskOptions opt_;
  Adaptor adaptor_{};
  std::unique_ptr<Tree> tree_;
  std::vector<std::vector<index_t>> positives_, non_negatives_;
};

}  // namespace mssplace
