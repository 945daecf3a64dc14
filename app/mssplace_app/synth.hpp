#pragma once
// The synthetic multi-sensor world of `mssplace synth` (docs/synthetic-world.md):
// scene and ray casting, the procedural town, tracks, sensors, text and the
// dataset writer (OpenPlaceRecognition Oxford layout).
#include "mssplace_app/synth/generate.hpp"
#include "mssplace_app/synth/render.hpp"
#include "mssplace_app/synth/scene.hpp"
#include "mssplace_app/synth/text.hpp"
#include "mssplace_app/synth/track.hpp"
#include "mssplace_app/synth/world.hpp"
