#pragma once
// Visualisation: PNG line plots (AR@N curves).
#include "mssplace/viz/plot.hpp"
