#!/usr/bin/env bash
# Configures and builds into ./build (or $BUILD_DIR). Extra arguments go to cmake;
# BUILD_TARGETS="bench ..." builds only those targets (default: everything).
set -euo pipefail
cd "$(dirname "$0")/.."
build_dir=${BUILD_DIR:-build}
# ccache, when present, makes rebuilds of unchanged files (another build folder, a clean
# clone of the same commit) nearly free.
launcher=()
if command -v ccache >/dev/null 2>&1; then
  launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
  export CCACHE_BASEDIR="${CCACHE_BASEDIR:-$(cd .. && pwd)}"
  # With debug info ccache hashes the build folder too, so a clone in another folder (CI's)
  # would never hit the developers' cache: paths are relative to the base folder already.
  export CCACHE_NOHASHDIR="${CCACHE_NOHASHDIR:-1}"
  # Both builds (plain and sanitized) of the whole tree fit.
  export CCACHE_MAXSIZE="${CCACHE_MAXSIZE:-8G}"
fi
cmake -S . -B "$build_dir" -G Ninja -DCMAKE_BUILD_TYPE=${BUILD_TYPE:-RelWithDebInfo} -DHB_WERROR=ON \
  "${launcher[@]}" "$@" >/dev/null
targets=()
for t in ${BUILD_TARGETS:-}; do targets+=(--target "$t"); done
cmake --build "$build_dir" -j"$(nproc)" "${targets[@]}"
