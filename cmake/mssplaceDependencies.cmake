# The dependencies that mssplace's public headers include, for our own build
# (CMakeLists.txt) and for a consumer of the installed package
# (mssplaceConfig.cmake includes this file from its install folder). Everything
# is searched on the machine that configures, so the package records no paths
# of the machine that installed it. Debian packages in brackets.
#
#   Eigen3::Eigen              Eigen 3.4                 [libeigen3-dev]           required
#   nlohmann_json::nlohmann_json                         [nlohmann-json3-dev]      required
#   nanoflann::nanoflann       KD-tree (train/neighbours.hpp)  [libnanoflann-dev]  required
#   mssplace::stb              <stb/stb_image.h>, <stb/stb_image_write.h> (io/stb.hpp)  [libstb-dev]  required
#   OpenMP::OpenMP_CXX         when MSSPLACE_USE_OPENMP  [libgomp, with g++]
#   mssplace::openblas         the OpenMP build of OpenBLAS: cblas.h + libopenblas, the GEMM of
#                              kernels/gemm.hpp (MSSPLACE_HAS_BLAS)  [libopenblas-openmp-dev]  optional
#   mssplace::hnswlib          <hnswlib/hnswlib.h> for eval/hnsw.hpp only (not in the umbrella
#                              headers; MSSPLACE_HAS_HNSWLIB)  [libhnswlib-dev]  optional
#
# Inputs: MSSPLACE_USE_OPENMP, MSSPLACE_FIND_OPENBLAS (search OpenBLAS), MSSPLACE_REQUIRE_OPENBLAS
# (fail without it: the installed package was built with it). Outputs: MSSPLACE_OPENBLAS_FOUND,
# MSSPLACE_HNSWLIB_FOUND, and the targets above. The imported targets are GLOBAL in our own
# build (a parent project of add_subdirectory links them through mssplace::mssplace).
include_guard(DIRECTORY)
if(PROJECT_NAME STREQUAL "mssplace")
  set(_mssplace_global GLOBAL)
else()
  set(_mssplace_global)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(nanoflann REQUIRED)
if(MSSPLACE_USE_OPENMP)
  find_package(OpenMP REQUIRED COMPONENTS CXX)
endif()

# Header-only libraries without a CMake package of their own: an INTERFACE IMPORTED
# target with the folder that holds the header (left out when it is a compiler default,
# e.g. /usr/include, which CMake never passes as -I), and the compile definitions in ARGN.
function(_mssplace_header_target target var header package required)
  find_path(${var} ${header} DOC "folder holding <${header}> (${package})")
  if(NOT ${var})
    if(required)
      message(FATAL_ERROR "mssplace: <${header}> not found: apt-get install ${package}, or set ${var}")
    endif()
    set(${var}_FOUND FALSE PARENT_SCOPE)
    return()
  endif()
  if(NOT TARGET ${target})
    add_library(${target} INTERFACE IMPORTED ${_mssplace_global})
    set_target_properties(${target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${${var}}"
                                               INTERFACE_COMPILE_DEFINITIONS "${ARGN}")
  endif()
  set(${var}_FOUND TRUE PARENT_SCOPE)
endfunction()

_mssplace_header_target(mssplace::stb MSSPLACE_STB_INCLUDE_DIR stb/stb_image.h libstb-dev TRUE)
_mssplace_header_target(mssplace::hnswlib MSSPLACE_HNSWLIB_INCLUDE_DIR hnswlib/hnswlib.h libhnswlib-dev FALSE
                        MSSPLACE_HAS_HNSWLIB=1)
set(MSSPLACE_HNSWLIB_FOUND ${MSSPLACE_HNSWLIB_INCLUDE_DIR_FOUND})

# OpenBLAS, its OpenMP build only: it shares libgomp's thread pool with our kernels,
# while the pthread build starts a second, competing pool. Debian installs each build
# in its own subfolder (openblas-openmp/, openblas-pthread/) of the standard library
# and include folders; the search looks there, and the library found must resolve into
# an OpenMP build's folder (set MSSPLACE_OPENBLAS_LIBRARY and MSSPLACE_OPENBLAS_INCLUDE_DIR
# to a folder named *openmp* for another layout).
set(MSSPLACE_OPENBLAS_FOUND FALSE)
if(MSSPLACE_FIND_OPENBLAS OR MSSPLACE_REQUIRE_OPENBLAS)
  if(NOT TARGET mssplace::openblas)
    find_path(MSSPLACE_OPENBLAS_INCLUDE_DIR cblas.h PATH_SUFFIXES openblas-openmp
              DOC "folder holding the OpenMP build of OpenBLAS's cblas.h")
    find_library(MSSPLACE_OPENBLAS_LIBRARY NAMES openblas PATH_SUFFIXES openblas-openmp
                 DOC "the OpenMP build of libopenblas")
    set(_ok FALSE)
    if(MSSPLACE_OPENBLAS_INCLUDE_DIR AND MSSPLACE_OPENBLAS_LIBRARY)
      get_filename_component(_real "${MSSPLACE_OPENBLAS_LIBRARY}" REALPATH)
      if(_real MATCHES "openmp")
        set(_ok TRUE)
      endif()
    endif()
    if(_ok)
      add_library(mssplace::openblas UNKNOWN IMPORTED ${_mssplace_global})
      set_target_properties(mssplace::openblas PROPERTIES
        IMPORTED_LOCATION "${MSSPLACE_OPENBLAS_LIBRARY}"
        INTERFACE_INCLUDE_DIRECTORIES "${MSSPLACE_OPENBLAS_INCLUDE_DIR}")
    endif()
  endif()
  if(TARGET mssplace::openblas)
    set(MSSPLACE_OPENBLAS_FOUND TRUE)
  elseif(MSSPLACE_REQUIRE_OPENBLAS)
    message(FATAL_ERROR "mssplace was installed with OpenBLAS (OpenMP build), which is not found here: "
                        "apt-get install libopenblas-openmp-dev, or set MSSPLACE_OPENBLAS_LIBRARY and "
                        "MSSPLACE_OPENBLAS_INCLUDE_DIR")
  endif()
endif()
