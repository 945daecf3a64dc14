# The `mssplace` command-line tool. Each subcommand lives in its own
# apps/mssplace/cmd_<name>.cpp and registers itself (see command.hpp), so
# adding a command means adding a file.
find_package(CLI11 REQUIRED)
file(GLOB _cmd_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/mssplace/*.cpp)
add_executable(mssplace_cli ${_cmd_srcs})
set_target_properties(mssplace_cli PROPERTIES OUTPUT_NAME mssplace RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
target_link_libraries(mssplace_cli PRIVATE mssplace mssplace_app mssplace_warnings mssplace_native CLI11::CLI11)
target_include_directories(mssplace_cli PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/mssplace)
target_compile_options(mssplace_cli PRIVATE -O2)
if(TARGET mssplace_mpi)
  target_link_libraries(mssplace_cli PRIVATE mssplace_mpi)
endif()
include(GNUInstallDirs)
install(TARGETS mssplace_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
