#pragma once
// Core: errors, shapes, tensors, the allocator, RNG, threads and the autograd tape.
#include "mssplace/autograd/context.hpp"
#include "mssplace/autograd/gradcheck.hpp"
#include "mssplace/autograd/param.hpp"
#include "mssplace/core/allocator.hpp"
#include "mssplace/core/error.hpp"
#include "mssplace/core/geo.hpp"
#include "mssplace/core/parallel.hpp"
#include "mssplace/core/rng.hpp"
#include "mssplace/core/shape.hpp"
#include "mssplace/core/tensor.hpp"
