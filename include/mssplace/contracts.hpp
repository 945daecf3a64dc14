#pragma once
// Contracts: the layer and module concepts and the metric-learning vocabulary
// (Triplets, masks, loss results and the policy concepts).
#include "mssplace/contracts/layer.hpp"
#include "mssplace/contracts/metric_learning.hpp"
