#pragma once
// Utilities: progress reporting.
#include "mssplace/util/progress.hpp"
