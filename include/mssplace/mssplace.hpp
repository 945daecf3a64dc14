#pragma once
// Umbrella header: everything in mssplace. Fine-grained includes
// (mssplace/ops/conv2d.hpp, ...) stay usable and are faster to compile.
#include "mssplace/core.hpp"
#include "mssplace/ops.hpp"
#include "mssplace/layers.hpp"
#include "mssplace/compose.hpp"
#include "mssplace/io.hpp"
