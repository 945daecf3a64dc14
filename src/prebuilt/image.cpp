// mssplace::prebuilt, part image: explicit instantiations of the float models that
// models/prebuilt.hpp declares extern for consumers built with MSSPLACE_PREBUILT.
// The other parts' entities are declared extern here, so each is compiled once.
#define MSSPLACE_PREBUILT_BUILDING
#include "mssplace/models/prebuilt.hpp"

namespace mssplace {
MSSPLACE_PREBUILT_CLOUD(MSSPLACE_EXTERN_TEMPLATE)
MSSPLACE_PREBUILT_FUSION(MSSPLACE_EXTERN_TEMPLATE)
MSSPLACE_PREBUILT_FUNCTIONS(MSSPLACE_EXTERN_FUNCTION)
MSSPLACE_PREBUILT_IMAGE(MSSPLACE_INSTANTIATE_TEMPLATE)

}  // namespace mssplace
