// mssplace::prebuilt: the explicit instantiations that models/prebuilt.hpp declares
// extern for consumers built with MSSPLACE_PREBUILT.
#define MSSPLACE_PREBUILT_BUILDING
#include "mssplace/models/prebuilt.hpp"

namespace mssplace {
#define MSSPLACE_INSTANTIATE(...) template struct __VA_ARGS__;
MSSPLACE_PREBUILT_MODELS(MSSPLACE_INSTANTIATE)
#undef MSSPLACE_INSTANTIATE
#define MSSPLACE_INSTANTIATE_FUNCTION(R, F, ...) template R F(__VA_ARGS__);
MSSPLACE_PREBUILT_FUNCTIONS(MSSPLACE_INSTANTIATE_FUNCTION)
#undef MSSPLACE_INSTANTIATE_FUNCTION
}  // namespace mssplace
