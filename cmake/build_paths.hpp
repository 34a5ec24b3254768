// The source folder and the `bench` program of this build, for the tests, benchmarks and
// tools (cmake/build_paths.cmake). They are defined in one generated file of the build folder
// rather than as macros on every compiler command line: so the absolute paths, which differ
// from clone to clone, are compiled into that file alone, and every other object is the same
// in any folder, which lets ccache serve a fresh clone from another folder's build.
#pragma once

namespace hb::build_paths {
const char* source_dir();
const char* bench_exe();
}  // namespace hb::build_paths

#define HB_SOURCE_DIR (::hb::build_paths::source_dir())
#define HB_BENCH_EXE (::hb::build_paths::bench_exe())
