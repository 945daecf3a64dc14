#pragma once
// Visualisation: PNG line plots (AR@N curves).
#include "mssplace_app/viz/plot.hpp"
