# The application layer (docs/architecture.md "Library and application"): the code
# of the `mssplace` tool and the examples rather than of the library: the synthetic
# world (synth/), plots (viz/), the terminal progress bar (progress/), the inference
# registry (infer/) and the training recipes (recipes/). Header-only, on top of the
# library; include as "mssplace_app/<room>/<name>.hpp".
# Not installed: the installed package (find_package(mssplace)) is the library alone;
# the installed `mssplace` binary carries the application layer compiled in.
add_library(mssplace_app INTERFACE)
add_library(mssplace::app ALIAS mssplace_app)
target_include_directories(mssplace_app INTERFACE $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>)
target_link_libraries(mssplace_app INTERFACE mssplace)
