# One test executable per library folder (tests mirror include/mssplace/<folder>/),
# each made of several translation units that share one doctest main; the
# application layer's rooms (app/mssplace_app/<room>/) are tested in
# tests/app/<room>/ (executables test_app_<room>, ctest names app/<room>/...).
find_package(doctest REQUIRED)
include(doctest)

set(MSSPLACE_TEST_OPT "-O2" CACHE STRING "Optimisation flag of the tests (the sanitizer build uses -O1)")

# Everything a test needs to find its golden files and the shared real data: <name>, an
# interface target, and <name>_main, the doctest main <main_src> (an object library).
# NATIVE: with -march=native (mssplace_native); without it, as a user's plain build compiles.
function(mssplace_add_test_support name main_src)
  cmake_parse_arguments(PARSE_ARGV 2 arg "NATIVE" "" "")
  add_library(${name}_main OBJECT ${main_src})
  target_link_libraries(${name}_main PUBLIC mssplace doctest::doctest)
  add_library(${name} INTERFACE)
  target_link_libraries(${name} INTERFACE mssplace mssplace_app mssplace_warnings doctest::doctest)
  if(arg_NATIVE)
    target_link_libraries(${name} INTERFACE mssplace_native)
  endif()
  if(TARGET mssplace::hnswlib)  # tests/eval/hnsw.test.cpp
    target_link_libraries(${name} INTERFACE mssplace::hnswlib)
  endif()
  target_include_directories(${name} INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} INTERFACE
    MSSPLACE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    MSSPLACE_GOLDEN_DIR="${CMAKE_CURRENT_SOURCE_DIR}/golden"
    MSSPLACE_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data"
    MSSPLACE_PROJECT_VERSION="${PROJECT_VERSION}")
  target_compile_options(${name} INTERFACE ${MSSPLACE_TEST_OPT})
endfunction()
mssplace_add_test_support(mssplace_test_support support/main.cpp NATIVE)
# A subset of test folders or files (;-list of "dir" or "dir/name" for dir/name.test.cpp,
# e.g. the sanitizer build's, scripts/sanitize.sh); empty = every folder
# plus the header, ODR, compile-fail and install checks.
set(MSSPLACE_TEST_DIRS "" CACHE STRING "Only build the tests of these folders (empty = all)")

file(GLOB _test_dirs LIST_DIRECTORIES true RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/*)
file(GLOB _app_dirs LIST_DIRECTORIES true RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/app/*)
list(REMOVE_ITEM _test_dirs app)
list(APPEND _test_dirs ${_app_dirs})  # "app/<room>"
foreach(dir IN LISTS _test_dirs)
  if(NOT IS_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/${dir})
    continue()
  endif()
  file(GLOB _srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/*.test.cpp)
  if(NOT _srcs OR (dir STREQUAL "apps" AND NOT TARGET mssplace_cli))  # tests/apps runs the built CLI
    continue()
  endif()
  if(MSSPLACE_TEST_DIRS AND NOT dir IN_LIST MSSPLACE_TEST_DIRS)  # else only the listed files "dir/name"
    set(_keep)
    foreach(src IN LISTS _srcs)
      get_filename_component(_name ${src} NAME)
      string(REGEX REPLACE "\\.test\\.cpp$" "" _name "${_name}")
      if("${dir}/${_name}" IN_LIST MSSPLACE_TEST_DIRS)
        list(APPEND _keep ${src})
      endif()
    endforeach()
    if(NOT _keep)
      continue()
    endif()
    set(_srcs ${_keep})
  endif()
  string(REPLACE "/" "_" exe "test_${dir}")
  add_executable(${exe} ${_srcs} $<TARGET_OBJECTS:mssplace_test_support_main>)
  target_link_libraries(${exe} PRIVATE mssplace_test_support)
  # A ctest entry that runs no test case fails (a ';' in a TEST_CASE name splits
  # it into entries that match nothing and would otherwise "pass").
  doctest_discover_tests(${exe} TEST_PREFIX "${dir}/" WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
    ADD_LABELS 1 PROPERTIES FAIL_REGULAR_EXPRESSION "test cases: +0 ")
endforeach()

# Every instruction-set path (core/isa.hpp, docs/performance.md "Runtime dispatch"):
# the op, kernel, sparse, k-NN and loss tests again, built without -march (as a
# user's plain Release build is), each run once per path with MSSPLACE_ISA set;
# a path this CPU cannot execute is reported as skipped (exit 77).
set(MSSPLACE_PORTABLE_TESTS "kernels;ops;sparse;eval/knn;train/triplet" CACHE STRING
    "Test folders or files rebuilt without -march and run on every instruction-set path (empty = none)")
if(NOT MSSPLACE_TEST_DIRS AND MSSPLACE_PORTABLE_TESTS)
  mssplace_add_test_support(mssplace_test_support_portable support/isa_main.cpp)
  foreach(item IN LISTS MSSPLACE_PORTABLE_TESTS)
    if(IS_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/${item})
      file(GLOB _srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${item}/*.test.cpp)
    else()
      set(_srcs ${CMAKE_CURRENT_SOURCE_DIR}/${item}.test.cpp)
    endif()
    string(REPLACE "/" "_" exe "test_portable_${item}")
    add_executable(${exe} ${_srcs} $<TARGET_OBJECTS:mssplace_test_support_portable_main>)
    target_link_libraries(${exe} PRIVATE mssplace_test_support_portable)
    foreach(isa avx512 avx2 generic)
      add_test(NAME portable/${isa}/${item} COMMAND ${exe} WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
      set_tests_properties(portable/${isa}/${item} PROPERTIES ENVIRONMENT MSSPLACE_ISA=${isa}
        SKIP_RETURN_CODE 77 LABELS portable FAIL_REGULAR_EXPRESSION "test cases: +0 ")
    endforeach()
  endforeach()
  # The frozen descriptors of every model on the forced paths of this build (exact on
  # its own path above; here to 1e-5): MSSPLACE_ISA selects the GEMM and lane kernels.
  if(TARGET test_models)
    foreach(isa avx2 generic)
      add_test(NAME portable/${isa}/models/frozen COMMAND test_models "-tc=frozen*" WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
      set_tests_properties(portable/${isa}/models/frozen PROPERTIES ENVIRONMENT MSSPLACE_ISA=${isa}
        LABELS portable FAIL_REGULAR_EXPRESSION "test cases: +0 ")
    endforeach()
  endif()
endif()

# Fuzz corpus replay (docs/reliability.md): every checked-in input of
# tests/fuzz/corpus/<harness>/ through its harness, without libFuzzer.
if(NOT MSSPLACE_TEST_DIRS OR "fuzz" IN_LIST MSSPLACE_TEST_DIRS)
  add_subdirectory(fuzz)
endif()
if(MSSPLACE_TEST_DIRS)
  return()
endif()

# Every public header (and every application-layer header) compiles on its own
# (self-containment), and two TUs that include everything link together (no
# non-inline definitions in headers).
file(GLOB_RECURSE _headers CONFIGURE_DEPENDS RELATIVE ${PROJECT_SOURCE_DIR}/include
     ${PROJECT_SOURCE_DIR}/include/mssplace/*.hpp)
file(GLOB_RECURSE _app_headers CONFIGURE_DEPENDS RELATIVE ${PROJECT_SOURCE_DIR}/app
     ${PROJECT_SOURCE_DIR}/app/mssplace_app/*.hpp)
list(APPEND _headers ${_app_headers})
set(_hdr_srcs)
foreach(h IN LISTS _headers)
  string(MAKE_C_IDENTIFIER "${h}" id)
  set(src ${CMAKE_CURRENT_BINARY_DIR}/headers/${id}.cpp)
  file(WRITE ${src}.in "#include <${h}>\n#include <${h}>\n")
  configure_file(${src}.in ${src} COPYONLY)
  list(APPEND _hdr_srcs ${src})
endforeach()
# Part of the normal build (ALL): a header that does not compile on its own
# (included twice, -Wall -Wextra -Werror) fails the build itself.
add_library(mssplace_header_check OBJECT ${_hdr_srcs})
target_link_libraries(mssplace_header_check PRIVATE mssplace mssplace_app mssplace_warnings)
if(TARGET mssplace::hnswlib)  # eval/hnsw.hpp
  target_link_libraries(mssplace_header_check PRIVATE mssplace::hnswlib)
endif()
target_compile_options(mssplace_header_check PRIVATE -O0 -fsyntax-only)
if(TARGET mssplace_mpi)  # train/mpi_collective.hpp is empty without MPI
  target_link_libraries(mssplace_header_check PRIVATE mssplace_mpi)
endif()

add_executable(mssplace_odr_check support/odr_a.cpp support/odr_b.cpp)
target_link_libraries(mssplace_odr_check PRIVATE mssplace mssplace_app mssplace_warnings)
target_compile_options(mssplace_odr_check PRIVATE -O0)
add_test(NAME headers/odr_link COMMAND mssplace_odr_check)

# Compile-fail tests: each file compiles without MSSPLACE_SHOULD_FAIL and must fail
# with it, printing the expected diagnostic (first line of the file: // EXPECT: regex).
file(GLOB _fail_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/compile_fail/*.cpp)
get_target_property(_eigen_inc Eigen3::Eigen INTERFACE_INCLUDE_DIRECTORIES)
foreach(src IN LISTS _fail_srcs)
  get_filename_component(name ${src} NAME_WE)
  file(STRINGS ${src} _expect REGEX "^// EXPECT: ")
  string(REPLACE "// EXPECT: " "" _expect "${_expect}")
  set(_cmd ${CMAKE_CXX_COMPILER} -std=c++20 -fsyntax-only -I${PROJECT_SOURCE_DIR}/include -isystem ${_eigen_inc} ${src})
  add_test(NAME compile_fail/${name}_ok COMMAND ${_cmd})
  add_test(NAME compile_fail/${name} COMMAND ${_cmd} -DMSSPLACE_SHOULD_FAIL)
  set_tests_properties(compile_fail/${name} PROPERTIES PASS_REGULAR_EXPRESSION "${_expect}")
endforeach()

# The installed package works for a consumer: install into a scratch prefix,
# then configure and build tests/consumer against it with find_package.
add_test(NAME install/find_package
  COMMAND ${CMAKE_COMMAND}
    -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DBINARY_DIR=${CMAKE_BINARY_DIR}
    -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/install_test
    -DEXPECT_PREBUILT=$<TARGET_EXISTS:mssplace_prebuilt>
    -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run_install_test.cmake)
add_test(NAME install/add_subdirectory
  COMMAND ${CMAKE_COMMAND}
    -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/subdir_test
    -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run_subdir_test.cmake)
set_tests_properties(install/find_package install/add_subdirectory PROPERTIES TIMEOUT 600)

# tests/apps runs the built `mssplace` (its path compiled in).
if(TARGET test_apps)
  target_compile_definitions(test_apps PRIVATE MSSPLACE_CLI="$<TARGET_FILE:mssplace_cli>")
  add_dependencies(test_apps mssplace_cli)
  # the mpirun cases of tests/apps/train_mpi.test.cpp exist only when MPI is found
  if(TARGET mssplace_mpi AND MPIEXEC_EXECUTABLE)
    target_compile_definitions(test_apps PRIVATE MSSPLACE_MPIEXEC="${MPIEXEC_EXECUTABLE}")
  endif()
endif()

# Compile budget (issue 18, docs/performance.md "Compile time"): the umbrella + MSSPlaceLIST +
# image-branch probe, linked with mssplace::prebuilt, must compile within 1 GB of peak compiler
# memory at -O0 -g and at -O3, and within 1.5x of the 15 s / 25 s time budgets in CPU time (wall
# time is reported only: the machine is shared). Two compiles, ~26 s of CPU: `ctest -L compile_budget`; benchmarks/compile_budget.sh runs
# the same with the header-only figures beside it.
if(TARGET mssplace_prebuilt)
  set(_budget_defs)  # what mssplace::mssplace defines for its consumers
  if(MSSPLACE_USE_OPENMP)
    list(APPEND _budget_defs --define MSSPLACE_HAS_OPENMP=1)
  endif()
  if(MSSPLACE_OPENBLAS_FOUND)
    list(APPEND _budget_defs --define MSSPLACE_HAS_BLAS=1)
  endif()
  add_test(NAME compile_budget/umbrella_list
    COMMAND bash ${PROJECT_SOURCE_DIR}/tools/compile_probe/measure.sh --prebuilt $<TARGET_FILE:mssplace_prebuilt>
      ${_budget_defs} --budget-mb 1000 --budget-s "-O0 -g=15" --budget-s "-O3=25" --slack 1.5)
  set_tests_properties(compile_budget/umbrella_list PROPERTIES LABELS compile_budget TIMEOUT 300)
endif()
