#pragma once
// Compile-time composition: Sequential, Residual, Parallel, Repeat, Named.
#include "mssplace/compose/checks.hpp"
#include "mssplace/compose/identity.hpp"
#include "mssplace/compose/named.hpp"
#include "mssplace/compose/parallel.hpp"
#include "mssplace/compose/repeat.hpp"
#include "mssplace/compose/residual.hpp"
#include "mssplace/compose/sequential.hpp"
