# Google Benchmark binaries, one per benchmarks/bench_<area>.cpp. Each is
# smoke-run once by ctest (one short repetition) so they cannot rot.
find_package(benchmark REQUIRED)
file(GLOB _benches CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(src IN LISTS _benches)
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  if(TARGET mssplace::hnswlib)  # bench_eval.cpp
    target_link_libraries(${name} PRIVATE mssplace::hnswlib)
  endif()
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/benchmarks)
  target_link_libraries(${name} PRIVATE mssplace mssplace_app mssplace_warnings mssplace_native benchmark::benchmark)
  target_compile_options(${name} PRIVATE -O3)
  # A file may narrow its smoke run with a line "// smoke-filter: REGEX".
  file(STRINGS ${src} _filter REGEX "^// smoke-filter: ")
  string(REPLACE "// smoke-filter: " "" _filter "${_filter}")
  if(NOT _filter)
    set(_filter ".")
  endif()
  if(MSSPLACE_BUILD_TESTS)
    add_test(NAME benchmarks/${name}_smoke COMMAND ${name} --benchmark_min_time=0.00001
             --benchmark_filter=${_filter})
  endif()
endforeach()
# bench_mpi measures the MPI collectives when MPI was found (run it under mpirun).
if(TARGET mssplace_mpi)
  target_link_libraries(bench_mpi PRIVATE mssplace_mpi)
endif()
