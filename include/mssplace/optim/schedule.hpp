#pragma once
// MultiStepLR: torch.optim.lr_scheduler.MultiStepLR as the Trainer's Schedule
// policy (contracts/metric_learning.hpp). The learning rate of epoch e (from 1)
// is base_lr * gamma^(number of milestones < e): torch's rate after e - 1 calls of
// step(). MSSPlace uses milestones {40, 60}, gamma 0.1. The power is multiplied
// out milestone by milestone (not pow()), so the rates are the bits the trainer
// has always used; like torch, the milestones may come in any order and a
// repeated one applies gamma twice.
#include <vector>

#include "mssplace/contracts/metric_learning.hpp"

namespace mssplace::optim {

struct MultiStepLR {
  std::vector<int> milestones{40, 60};
  double gamma = 0.1;
  double lr(int epoch, double base_lr) const {
    double lr = base_lr;
    for (int m : milestones)
      if (epoch > m) lr *= gamma;
    return lr;
  }
};
static_assert(check_schedule<MultiStepLR>());

}  // namespace mssplace::optim
