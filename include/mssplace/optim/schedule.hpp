#pragma once
// MultiStepLR: torch.optim.lr_scheduler.MultiStepLR. After `epoch` calls of
// step(), lr = base_lr * gamma^(number of milestones <= epoch). MSSPlace uses
// milestones {40, 60}, gamma 0.1, stepped once per epoch. Works with any
// optimizer that has lr() / set_lr().
#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

#include "mssplace/contracts/metric_learning.hpp"
#include "mssplace/core/error.hpp"

namespace mssplace::optim {

template <class Optimizer>
class MultiStepLR {
 public:
  MultiStepLR(Optimizer& opt, std::vector<int> milestones, double gamma = 0.1)
      : opt_(opt), milestones_(std::move(milestones)), gamma_(gamma), base_lr_(opt.lr()) {
    MSSPLACE_CHECK(std::is_sorted(milestones_.begin(), milestones_.end()), ValueError,
                   "MultiStepLR: milestones must be increasing");
  }

  /// Learning rate for a given epoch count (closed form).
  double lr_at(int epoch) const {
    const auto k = std::upper_bound(milestones_.begin(), milestones_.end(), epoch) - milestones_.begin();
    return base_lr_ * std::pow(gamma_, double(k));
  }
  /// Ends an epoch: advances the count and sets the optimizer's lr.
  void step() {
    ++epoch_;
    opt_.set_lr(lr_at(epoch_));
  }
  int epoch() const { return epoch_; }
  /// Restores the position (checkpoint resume) and the matching lr.
  void set_epoch(int e) {
    epoch_ = e;
    opt_.set_lr(lr_at(epoch_));
  }

 private:
  Optimizer& opt_;
  std::vector<int> milestones_;
  double gamma_;
  double base_lr_;
  int epoch_ = 0;
};

}  // namespace mssplace::optim

namespace mssplace {

/// The Trainer's schedule policy (MultiStepLR): lr * gamma^(number of milestones < e) for
/// epoch e, multiplied out step by step (not pow(), so the rates are the bits the trainer
/// always used); MultiStepLR above drives an optimiser directly.
struct MultiStepSchedule {
  std::vector<int> milestones{40, 60};
  double gamma = 0.1;
  double lr(int e, double base_lr) const {
    double lr = base_lr;
    for (int m : milestones)
      if (e > m) lr *= gamma;
    return lr;
  }
};
static_assert(check_schedule<MultiStepSchedule>());

}  // namespace mssplace
