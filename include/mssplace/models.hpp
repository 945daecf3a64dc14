#pragma once
// Models: the MSSPlace branches built from layers and compose.
#include "mssplace/models/image_branch.hpp"
#include "mssplace/models/late_fusion.hpp"
#include "mssplace/models/mssplace.hpp"
#include "mssplace/models/raw_pixels.hpp"
#include "mssplace/models/resnet.hpp"
#include "mssplace/models/text_model.hpp"
#include "mssplace/models/minkfpn.hpp"
#include "mssplace/models/minkloc3d.hpp"
#include "mssplace/models/sparse_blocks.hpp"
#include "mssplace/models/prebuilt.hpp"
