#include <mssplace/mssplace.hpp>
#include <mssplace_app/mssplace_app.hpp>
int odr_b() { return 42; }
