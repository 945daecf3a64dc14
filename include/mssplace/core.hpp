#pragma once
// Core: errors, shapes, tensors, the allocator, RNG, threads and geodesy (the
// bottom room: it includes nothing else of mssplace). The tape is in
// mssplace/autograd.hpp and the layer and policy concepts in mssplace/contracts.hpp.
#include "mssplace/core/allocator.hpp"
#include "mssplace/core/error.hpp"
#include "mssplace/core/geo.hpp"
#include "mssplace/core/parallel.hpp"
#include "mssplace/core/rng.hpp"
#include "mssplace/core/shape.hpp"
#include "mssplace/core/simd.hpp"
#include "mssplace/core/tensor.hpp"
