#pragma once
// File formats: safetensors, atomic writes.
#include "mssplace/io/atomic_file.hpp"
#include "mssplace/io/safetensors.hpp"
#include "mssplace/io/state_dict.hpp"
