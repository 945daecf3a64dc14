#pragma once
// Metric learning and training: distances, mining, losses, samplers, batch-size policies.
#include "mssplace/loss/distance.hpp"
#include "mssplace/loss/triplet_margin.hpp"
#include "mssplace/contracts/metric_learning.hpp"
#include "mssplace/mining/batch_hard.hpp"
#include "mssplace/mining/masks.hpp"
#include "mssplace/train/batch_sampler.hpp"
#include "mssplace/train/batch_size.hpp"
#include "mssplace/train/neighbours.hpp"
#include "mssplace/train/optimizer_concept.hpp"
#include "mssplace/train/policies.hpp"
#include "mssplace/train/trainer.hpp"
