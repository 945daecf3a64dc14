#pragma once
// Umbrella header: everything in mssplace. Fine-grained includes
// (mssplace/ops/conv2d.hpp, ...) stay usable and are faster to compile.
#include "mssplace/version.hpp"
#include "mssplace/core.hpp"
#include "mssplace/ops.hpp"
#include "mssplace/layers.hpp"
#include "mssplace/compose.hpp"
#include "mssplace/optim.hpp"
#include "mssplace/io.hpp"
#include "mssplace/sparse.hpp"
#include "mssplace/fusion.hpp"
#include "mssplace/models.hpp"
#include "mssplace/text.hpp"
#include "mssplace/data.hpp"
#include "mssplace/eval.hpp"
#include "mssplace/train.hpp"
#include "mssplace/util.hpp"
