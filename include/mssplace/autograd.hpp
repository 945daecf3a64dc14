#pragma once
// Autograd: the tape (Context, Var), parameters and the finite-difference gradcheck.
#include "mssplace/autograd/context.hpp"
#include "mssplace/autograd/gradcheck.hpp"
#include "mssplace/autograd/param.hpp"
