find_package(fmt REQUIRED)
find_package(OpenSSL REQUIRED)
find_package(CLI11 REQUIRED)

# The version and commit, looked up at every build (the commit changes without a re-configure).
set(HB_VERSION_CPP ${CMAKE_CURRENT_BINARY_DIR}/version_info.cpp)
add_custom_target(hb_version_info
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DVERSION=${PROJECT_VERSION}
          -DOUT=${HB_VERSION_CPP} -P ${PROJECT_SOURCE_DIR}/cmake/version.cmake
  BYPRODUCTS ${HB_VERSION_CPP}
  COMMENT "" VERBATIM)

# The application: configuration, instruments by URI, the run session and its recorder,
# analysis, reports and corrections. Everything `bench` does, as a library with unit tests.
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET GLOBAL cairo pangocairo)
# libcsv ships no pkg-config file.
find_library(HB_LIBCSV csv REQUIRED)
find_path(HB_LIBCSV_INCLUDE csv.h REQUIRED)
file(GLOB HB_BENCH_SOURCES CONFIGURE_DEPENDS src/*.cpp src/figures/*.cpp)
add_library(hb_bench STATIC ${HB_BENCH_SOURCES} ${HB_VERSION_CPP})
add_dependencies(hb_bench hb_version_info)
target_include_directories(hb_bench PUBLIC include)
target_link_libraries(hb_bench
  PUBLIC hb_sequencer hb_db hb_calib hb_instruments hb_common nlohmann_json::nlohmann_json
  PRIVATE hb_db_pg hb_sim hb_sim_servers hb_modbus hb_hmr2300 fmt::fmt OpenSSL::Crypto uuid
          PkgConfig::CAIRO ${HB_LIBCSV})
target_include_directories(hb_bench PRIVATE ${HB_LIBCSV_INCLUDE})

add_subdirectory(server)

# The command line: parsing, the terminal's progress display, signals. Thin.
file(GLOB HB_CLI_SOURCES CONFIGURE_DEPENDS cli/*.cpp)
add_executable(bench ${HB_CLI_SOURCES})
# Only the libraries bench uses: pkg-config's flags name some it never calls (libpangoft2),
# which would become runtime dependencies of the package for nothing.
target_link_options(bench PRIVATE -Wl,--as-needed)
target_link_libraries(bench PRIVATE hb_bench hb_server fmt::fmt CLI11::CLI11)
