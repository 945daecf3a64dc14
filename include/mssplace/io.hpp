#pragma once
// File formats: safetensors, .npy, CSV, atomic writes, state dicts.
#include "mssplace/io/atomic_file.hpp"
#include "mssplace/io/csv.hpp"
#include "mssplace/io/npy.hpp"
#include "mssplace/io/run_config.hpp"
#include "mssplace/io/safetensors.hpp"
#include "mssplace/io/state_dict.hpp"
