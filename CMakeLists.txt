cmake_minimum_required(VERSION 3.22)
project(helmholtz_bench VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

option(HB_WERROR "Treat warnings as errors" OFF)
option(HB_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(HB_BUILD_TESTS "Build the GoogleTest suites" ON)
option(HB_BUILD_BENCHMARKS "Build the Google Benchmark targets" ON)
option(HB_FUZZ "Build the libFuzzer targets of fuzz/ (clang only)" OFF)

add_compile_options(-Wall -Wextra -Wpedantic)
if(HB_WERROR)
  add_compile_options(-Werror)
endif()
if(HB_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
# Everything the fuzzers link must carry coverage and the sanitizers too.
if(HB_FUZZ AND CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(Boost 1.81 REQUIRED COMPONENTS url)
find_package(Threads REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(MODBUS REQUIRED IMPORTED_TARGET libmodbus)

# Unity batches; paths that let ccache serve another folder's build.
include(cmake/build_speed.cmake)
include(cmake/build_paths.cmake)

add_subdirectory(common)
add_subdirectory(calib)
add_subdirectory(db)
add_subdirectory(instruments)
add_subdirectory(sequencer)
add_subdirectory(analysis)
add_subdirectory(report)
add_subdirectory(app)
add_subdirectory(bench)
add_subdirectory(tools)

if(HB_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  add_subdirectory(tests)
endif()
if(HB_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_subdirectory(benchmarks)
endif()
# The fuzz targets: libFuzzer's with HB_FUZZ, else their bounded replays among the tests.
if(HB_FUZZ OR HB_BUILD_TESTS)
  add_subdirectory(fuzz)
endif()

# Installation and the Debian package (docs/install.md).
add_subdirectory(packaging)
