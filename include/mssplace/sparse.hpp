#pragma once
// The sparse 3-D engine (MinkowskiEngine 0.5.4 semantics on the CPU).
#include "mssplace/sparse/batch_norm.hpp"
#include "mssplace/sparse/channel_conv.hpp"
#include "mssplace/sparse/coordinate_manager.hpp"
#include "mssplace/sparse/coordinate_map.hpp"
#include "mssplace/sparse/elementwise.hpp"
#include "mssplace/sparse/kernel_map.hpp"
#include "mssplace/sparse/pooling.hpp"
#include "mssplace/sparse/quantize.hpp"
#include "mssplace/sparse/sparse_conv.hpp"
#include "mssplace/sparse/sparse_tensor.hpp"
