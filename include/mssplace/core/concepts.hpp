#pragma once
// Deprecated forwarding header (kept for one release): the layer concepts moved
// to contracts/layer.hpp, above autograd, so that core/ includes nothing above
// it. Include "mssplace/contracts/layer.hpp" instead. scripts/check_layout.sh
// lists this file as the one allowed upward include of core/.
#include "mssplace/contracts/layer.hpp"
