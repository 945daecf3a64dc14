cmake_minimum_required(VERSION 3.21)
project(mssplace VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Header-only C++20 multimodal place recognition (MSSPlace)")

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

option(MSSPLACE_USE_OPENMP "Use OpenMP for parallel kernels" ON)
option(MSSPLACE_BUILD_TESTS "Build the test suite" ${PROJECT_IS_TOP_LEVEL})
option(MSSPLACE_BUILD_EXAMPLES "Build the examples" ${PROJECT_IS_TOP_LEVEL})
option(MSSPLACE_BUILD_BENCHMARKS "Build the benchmarks" ${PROJECT_IS_TOP_LEVEL})
option(MSSPLACE_BUILD_APPS "Build the mssplace command-line tool" ${PROJECT_IS_TOP_LEVEL})

# GEMM backend of the dense kernels (kernels/gemm.hpp): the OpenMP build of
# OpenBLAS (Debian libopenblas-openmp-dev), which shares libgomp's pool with our
# kernels (the pthread build would start a second, competing pool). Without it
# the kernels fall back to Eigen's GEMM.
option(MSSPLACE_USE_OPENBLAS "GEMM via OpenBLAS (OpenMP build) when found" ON)
# Every dependency the public headers include, found the same way here and by
# the installed package's config on a consumer's machine (cmake/mssplaceDependencies.cmake).
set(MSSPLACE_FIND_OPENBLAS ${MSSPLACE_USE_OPENBLAS})
include(cmake/mssplaceDependencies.cmake)

# ---- the library: header-only INTERFACE target ------------------------------
add_library(mssplace INTERFACE)
add_library(mssplace::mssplace ALIAS mssplace)
target_compile_features(mssplace INTERFACE cxx_std_20)
target_include_directories(mssplace INTERFACE
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(mssplace INTERFACE Eigen3::Eigen nlohmann_json::nlohmann_json nanoflann::nanoflann mssplace::stb)
if(MSSPLACE_USE_OPENMP)
  target_link_libraries(mssplace INTERFACE OpenMP::OpenMP_CXX)
  target_compile_definitions(mssplace INTERFACE MSSPLACE_HAS_OPENMP=1)
endif()
if(MSSPLACE_OPENBLAS_FOUND)
  target_link_libraries(mssplace INTERFACE mssplace::openblas)
  target_compile_definitions(mssplace INTERFACE MSSPLACE_HAS_BLAS=1)
  message(STATUS "mssplace: GEMM via OpenBLAS (OpenMP build): ${MSSPLACE_OPENBLAS_LIBRARY}")
elseif(MSSPLACE_USE_OPENBLAS)
  message(STATUS "mssplace: OpenBLAS OpenMP build not found, GEMM via Eigen (apt-get install libopenblas-openmp-dev)")
endif()
# hnswlib is optional and not linked by mssplace::mssplace: only eval/hnsw.hpp (outside
# the umbrella headers) needs it, and a program that includes it links mssplace::hnswlib
# (which defines MSSPLACE_HAS_HNSWLIB=1).

# Data-parallel training (train/mpi_collective.hpp, `mpirun -np N mssplace train`):
# Open MPI (Debian libopenmpi-dev, openmpi-bin). Optional: without it the
# library, the CLI and the tests build and run in one process. Our own targets
# opt in by linking mssplace_mpi; a consumer links MPI::MPI_CXX and defines
# MSSPLACE_HAS_MPI itself.
option(MSSPLACE_WITH_MPI "Data-parallel training over MPI when MPI is found" ON)
if(MSSPLACE_WITH_MPI)
  set(MPI_CXX_SKIP_MPICXX ON)  # the C API only (no deprecated C++ bindings)
  find_package(MPI COMPONENTS CXX)
  if(MPI_CXX_FOUND)
    add_library(mssplace_mpi INTERFACE)
    target_link_libraries(mssplace_mpi INTERFACE MPI::MPI_CXX)
    target_compile_definitions(mssplace_mpi INTERFACE MSSPLACE_HAS_MPI=1)
    message(STATUS "mssplace: data-parallel training over MPI (${MPIEXEC_EXECUTABLE})")
  else()
    message(STATUS "mssplace: MPI not found, one-process training only (apt-get install libopenmpi-dev openmpi-bin)")
  endif()
endif()

# ---- mssplace::prebuilt: the float models compiled once (issue 18, lighter compiles) ----
# A static library of the explicit instantiations that include/mssplace/models/prebuilt.hpp
# lists (MSSPlace variants, branches, the k-NN and eigen-solver of the umbrella's inline code).
# Linking it defines MSSPLACE_PREBUILT for the consumer, whose translation units then take
# those from the library instead of instantiating them (docs/performance.md "Compile time").
# Built without -march: the installed library runs on any x86-64 (the kernels' ISA is the
# library's, not the consumer's flags). The headers stay usable header-only without it.
option(MSSPLACE_BUILD_PREBUILT "Build and install the mssplace::prebuilt library" ${PROJECT_IS_TOP_LEVEL})
set(_mssplace_arch_independent ARCH_INDEPENDENT)
if(MSSPLACE_BUILD_PREBUILT)
  add_library(mssplace_prebuilt STATIC src/prebuilt/image.cpp src/prebuilt/cloud.cpp src/prebuilt/fusion.cpp)
  add_library(mssplace::prebuilt ALIAS mssplace_prebuilt)
  set_target_properties(mssplace_prebuilt PROPERTIES EXPORT_NAME prebuilt POSITION_INDEPENDENT_CODE ON)
  target_link_libraries(mssplace_prebuilt PUBLIC mssplace)
  target_compile_definitions(mssplace_prebuilt INTERFACE MSSPLACE_PREBUILT=1)
  if(PROJECT_IS_TOP_LEVEL)
    target_compile_options(mssplace_prebuilt PRIVATE -Wall -Wextra -Wpedantic -Werror -Wno-maybe-uninitialized
      -Wno-uninitialized -Wno-missing-field-initializers)
  endif()
  install(TARGETS mssplace_prebuilt EXPORT mssplaceTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
  set(_mssplace_arch_independent)  # the package now carries a compiled library
endif()

install(TARGETS mssplace EXPORT mssplaceTargets)
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT mssplaceTargets NAMESPACE mssplace::
        DESTINATION ${CMAKE_INSTALL_DATADIR}/cmake/mssplace)
configure_package_config_file(cmake/mssplaceConfig.cmake.in
  ${PROJECT_BINARY_DIR}/mssplaceConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_DATADIR}/cmake/mssplace)
# ARCH_INDEPENDENT (dropped when mssplace::prebuilt is built) holds because the package records no path or library of the
# installing machine: the exported target names imported targets (mssplace::openblas,
# mssplace::stb, ...) that mssplaceConfig.cmake finds again on the consumer's machine.
write_basic_package_version_file(${PROJECT_BINARY_DIR}/mssplaceConfigVersion.cmake
  COMPATIBILITY SameMinorVersion ${_mssplace_arch_independent})
install(FILES ${PROJECT_BINARY_DIR}/mssplaceConfig.cmake
              ${PROJECT_BINARY_DIR}/mssplaceConfigVersion.cmake
              cmake/mssplaceDependencies.cmake
        DESTINATION ${CMAKE_INSTALL_DATADIR}/cmake/mssplace)

# ---- our own builds only: warnings and tuning never leak into users ---------
if(PROJECT_IS_TOP_LEVEL)
  if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
    set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
  endif()
  add_library(mssplace_warnings INTERFACE)
  target_compile_options(mssplace_warnings INTERFACE -Wall -Wextra -Wpedantic -Werror
    -Wno-maybe-uninitialized -Wno-uninitialized -Wno-missing-field-initializers)  # GCC 12 false positives inside avx512fintrin.h (Eigen, -march=native)
  # Eigen's own headers are system headers, so -Werror only sees our code.
  # Sanitizer build (.ci/run, docs/reliability.md): a separate build folder, e.g.
  #   cmake -S . -B build-asan -DMSSPLACE_SANITIZE=ON -DMSSPLACE_TEST_OPT=-O1 -DMSSPLACE_TEST_DIRS="ops;..."
  option(MSSPLACE_SANITIZE "Build our tests/apps with -fsanitize=address,undefined -fno-sanitize-recover=all" OFF)
  if(MSSPLACE_SANITIZE)
    add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
    add_link_options(-fsanitize=address,undefined -fno-sanitize-recover=all)
  endif()
  add_library(mssplace_native INTERFACE)
  option(MSSPLACE_NATIVE "Compile our tests/benchmarks/apps with -march=native" ON)
  if(MSSPLACE_NATIVE)
    target_compile_options(mssplace_native INTERFACE -march=native)
  endif()
endif()

# The application layer (app/: synth, viz, progress, infer, recipes): used by the
# CLI, the examples, the benchmarks and the tests; not installed (app/CMakeLists.txt).
add_subdirectory(app)
if(MSSPLACE_BUILD_APPS)
  add_subdirectory(apps)
endif()
if(MSSPLACE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(MSSPLACE_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()
if(MSSPLACE_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
