#pragma once
// The built-in tasks, in the order `--modality` lists them. Registering a
// modality is adding its task type here (or, outside the library, calling a
// recipe with BuiltinTasks::with<MyTask>: examples/custom_modality.cpp).
#include "mssplace/task/bev.hpp"
#include "mssplace/task/image.hpp"
#include "mssplace/task/lidar.hpp"
#include "mssplace/task/text.hpp"

namespace mssplace {

using BuiltinTasks = TaskList<LidarTask, ImageTask, SemanticTask, TextTask, BevTask<BevModel<float>>, BevTask<BevNetVladModel<float>>>;

}  // namespace mssplace
