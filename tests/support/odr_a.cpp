// Linked with odr_b.cpp: both include everything, so a non-inline definition
// in any header shows up as a duplicate symbol at link time.
#include <mssplace/mssplace.hpp>
int odr_b();
int main() { return odr_b() == 42 ? 0 : 1; }
