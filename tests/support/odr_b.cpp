#include <mssplace/mssplace.hpp>
int odr_b() { return 42; }
