#pragma once
// Deprecated forwarding header (kept for one release): the Miner and
// TripletLoss concepts, with Triplets and the masks, are in
// contracts/metric_learning.hpp; BatchHardMiner is in mining/batch_hard.hpp and
// TripletMarginLoss in loss/triplet_margin.hpp. Include those instead.
#include "mssplace/contracts/metric_learning.hpp"
