#pragma once
// The synthetic multi-sensor world of `mssplace synth` (docs/synthetic-world.md):
// scene and ray casting, the procedural town, tracks, sensors, text and the
// dataset writer (OpenPlaceRecognition Oxford layout).
#include "mssplace/synth/generate.hpp"
#include "mssplace/synth/render.hpp"
#include "mssplace/synth/scene.hpp"
#include "mssplace/synth/text.hpp"
#include "mssplace/synth/track.hpp"
#include "mssplace/synth/world.hpp"
