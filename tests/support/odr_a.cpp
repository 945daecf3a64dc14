// Linked with odr_b.cpp: both include everything (library and application layer), so a non-inline definition
// in any header shows up as a duplicate symbol at link time.
#include <mssplace/mssplace.hpp>
#include <mssplace_app/mssplace_app.hpp>
int odr_b();
int main() { return odr_b() == 42 ? 0 : 1; }
