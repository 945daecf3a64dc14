# The libFuzzer harnesses as plain programs (replay_main.cpp instead of
# libFuzzer's main): a regression test that runs every corpus file, built with
# the suite's compiler and, in the sanitizer build, with ASan + UBSan.
# scripts/fuzz.sh builds the same sources with clang -fsanitize=fuzzer to fuzz.
file(GLOB _harnesses CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)
foreach(src IN LISTS _harnesses)
  get_filename_component(h ${src} NAME_WE)
  add_executable(replay_${h} ${src} replay_main.cpp)
  target_link_libraries(replay_${h} PRIVATE mssplace_test_support)
  target_include_directories(replay_${h} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
  add_test(NAME fuzz/${h}_corpus COMMAND replay_${h} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${h})
endforeach()
