#pragma once
// All dense ops (the only code with hand-written backward passes).
#include "mssplace/ops/elementwise.hpp"
#include "mssplace/ops/linear.hpp"
