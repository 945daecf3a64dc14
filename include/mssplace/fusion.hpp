#pragma once
// Fusion modules: combine a list of [B, D] descriptors (cameras or modalities).
#include "mssplace/fusion/add.hpp"
#include "mssplace/fusion/attention_fusion.hpp"
#include "mssplace/fusion/concat.hpp"
#include "mssplace/fusion/gem_fusion.hpp"
#include "mssplace/fusion/mlp_fusion.hpp"
