#pragma once
// All dense layers (forward-only; built from ops).
#include "mssplace/layers/activation.hpp"
#include "mssplace/layers/batch_norm.hpp"
#include "mssplace/layers/conv2d.hpp"
#include "mssplace/layers/dropout.hpp"
#include "mssplace/layers/gem.hpp"
#include "mssplace/layers/init.hpp"
#include "mssplace/layers/layer_norm.hpp"
#include "mssplace/layers/linear.hpp"
#include "mssplace/layers/mlp.hpp"
#include "mssplace/layers/pool2d.hpp"
#include "mssplace/layers/self_attention.hpp"
