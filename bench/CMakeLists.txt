# The program `bench`: its front ends, the command line and the operator station (`bench
# serve`) with its web page, on the application (app/).
find_package(fmt REQUIRED)
find_package(CLI11 REQUIRED)

add_subdirectory(server)

# The command line: parsing, the terminal's progress display, signals. Thin.
file(GLOB HB_CLI_SOURCES CONFIGURE_DEPENDS cli/*.cpp)
add_executable(bench ${HB_CLI_SOURCES})
# Only the libraries bench uses: pkg-config's flags name some it never calls (libpangoft2),
# which would become runtime dependencies of the package for nothing.
target_link_options(bench PRIVATE -Wl,--as-needed)
# A file-local helper of the same name as cmd_run.cpp's (model_names): not batched with it.
hb_no_unity(bench cli/cmd_store.cpp)
target_link_libraries(bench PRIVATE hb_app hb_report hb_common hb_server fmt::fmt CLI11::CLI11)
# Not linked but loaded (a central store named): building bench builds its module too.
add_dependencies(bench hb_central)
