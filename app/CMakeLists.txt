# The application layer: what the CLI and the examples build on top of the
# library (synthetic world, plots, progress display, inference registry,
# training recipes), headers under app/mssplace_app/<room>/.
add_library(mssplace_app INTERFACE)
add_library(mssplace::app ALIAS mssplace_app)
target_include_directories(mssplace_app INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(mssplace_app INTERFACE mssplace)
