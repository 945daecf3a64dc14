#pragma once
// The library version, recorded in every checkpoint's configuration (io/run_config.hpp).
// It must equal CMakeLists.txt's project(VERSION ...); tests/io/run_config.test.cpp checks
// the two against each other, so bumping one without the other fails the build's tests.
namespace mssplace {

inline constexpr const char* version = "0.1.0";

}  // namespace mssplace
