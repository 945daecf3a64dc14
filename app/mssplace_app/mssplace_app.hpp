#pragma once
// Umbrella header of the application layer (target mssplace::app): the code of
// the `mssplace` tool and the examples, on top of the library <mssplace/mssplace.hpp>.
#include "mssplace_app/infer/config.hpp"
#include "mssplace_app/infer/registry.hpp"
#include "mssplace_app/progress/terminal.hpp"
#include "mssplace_app/synth.hpp"
#include "mssplace_app/viz.hpp"
