#pragma once
// Optimizers (torch.optim semantics) and learning-rate schedules.
#include "mssplace/optim/adam.hpp"
#include "mssplace/optim/param_list.hpp"
#include "mssplace/optim/schedule.hpp"
#include "mssplace/optim/sgd.hpp"
