#pragma once
// Tasks: one compile-time type per modality (what to load and how to augment it, how a
// batch becomes the model's input, which model and its descriptor size) and the registry.
#include "mssplace/task/bev.hpp"
#include "mssplace/task/image.hpp"
#include "mssplace/task/lidar.hpp"
#include "mssplace/task/registry.hpp"
#include "mssplace/task/task.hpp"
#include "mssplace/task/text.hpp"
