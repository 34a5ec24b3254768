#!/usr/bin/env bash
# Builds the Debian package of this working tree: bench and its man page into ./build (or
# $BUILD_DIR), then `cpack -G DEB` into OUT_DIR (default: BUILD_DIR/package), and prints the
# package's path. Install it with: sudo apt install ./PATH (docs/install.md).
#   scripts/package.sh [OUT_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
build_dir=${BUILD_DIR:-build}
out=${1:-$build_dir/package}
for tool in help2man:help2man dpkg-shlibdeps:dpkg-dev file:file cpack:cmake; do
  command -v "${tool%%:*}" >/dev/null ||
    { echo "package: '${tool%%:*}' not found: install the Debian package ${tool#*:}" >&2; exit 1; }
done
BUILD_TARGETS="bench hb_man" scripts/build.sh >&2
rm -f "$out"/helmholtz-bench_*.deb
cpack -G DEB --config "$build_dir/CPackConfig.cmake" -B "$out" >&2
ls "$out"/helmholtz-bench_*.deb
