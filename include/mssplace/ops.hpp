#pragma once
// All dense ops (the only code with hand-written backward passes).
#include "mssplace/ops/elementwise.hpp"
#include "mssplace/ops/linear.hpp"
#include "mssplace/ops/activation.hpp"
#include "mssplace/ops/bmm.hpp"
#include "mssplace/ops/dropout.hpp"
#include "mssplace/ops/gem.hpp"
#include "mssplace/ops/layer_norm.hpp"
#include "mssplace/ops/reduce.hpp"
#include "mssplace/ops/shape.hpp"
#include "mssplace/ops/softmax.hpp"
