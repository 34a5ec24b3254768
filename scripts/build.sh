#!/usr/bin/env bash
# Configures and builds into ./build (or $BUILD_DIR). Extra arguments go to cmake;
# BUILD_TARGETS="bench ..." builds only those targets (default: everything).
set -euo pipefail
cd "$(dirname "$0")/.."
build_dir=${BUILD_DIR:-build}
# ccache, when present, makes rebuilds of unchanged files (another build folder, a clean
# clone of the same commit) nearly free. CCACHE_BASEDIR makes the paths on the command line
# relative, and the build maps the source folder to "." in debug information and __FILE__
# (cmake/build_speed.cmake), so an object compiled in one clone is the same in any other; the
# working directory, which ccache hashes with -g, is then left out (CCACHE_NOHASHDIR). So CI's
# clone, in another folder, gets the objects a developer's clone compiled. Both builds of
# test.sh take a few hundred MB of cache per commit: a limit under 10 GB is raised to that.
launcher=()
if command -v ccache >/dev/null 2>&1; then
  launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
  export CCACHE_BASEDIR="${CCACHE_BASEDIR:-$(cd .. && pwd)}"
  export CCACHE_NOHASHDIR="${CCACHE_NOHASHDIR:-1}"
  max=$(ccache --get-config max_size 2>/dev/null | numfmt --from=auto 2>/dev/null || echo 0)
  if [ -z "${CCACHE_MAXSIZE:-}" ] && [ "$max" != 0 ] && [ "$max" -lt 10000000000 ]; then
    export CCACHE_MAXSIZE=10G
  fi
fi
cmake -S . -B "$build_dir" -G Ninja -DCMAKE_BUILD_TYPE=${BUILD_TYPE:-RelWithDebInfo} -DHB_WERROR=ON \
  "${launcher[@]}" "$@" >/dev/null
targets=()
for t in ${BUILD_TARGETS:-}; do targets+=(--target "$t"); done
cmake --build "$build_dir" -j"$(nproc)" "${targets[@]}"
