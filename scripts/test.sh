#!/usr/bin/env bash
# Builds and runs every test (ctest), with the output of failing tests shown; then the whole
# suite again built with AddressSanitizer + UndefinedBehaviorSanitizer into ./build-asan,
# which CI runs too. HB_SKIP_SANITIZE=1 skips the second pass for local use.
# Extra arguments go to cmake for both builds.
set -euo pipefail
cd "$(dirname "$0")/.."
build_dir=${BUILD_DIR:-build}
# Twice as many tests at once as there are cores: most of them wait on real time (a paced
# clock, a serial line, a server, a browser) far more than they compute; at one per core the
# two passes used about one core of two.
jobs=${TEST_JOBS:-$((2 * $(nproc)))}
scripts/build.sh "$@"
ctest --test-dir "$build_dir" --output-on-failure -j"$jobs" --timeout 600

if [ "${HB_SKIP_SANITIZE:-0}" = 1 ]; then
  echo "test: sanitizer pass skipped (HB_SKIP_SANITIZE=1)"
  exit 0
fi
# -O1: plain Debug makes the sanitized e2e runs several times slower for no better reports.
# The benchmarks are not tests, so they stay out of this build.
asan_dir=${ASAN_BUILD_DIR:-build-asan}
BUILD_DIR=$asan_dir BUILD_TYPE=Debug scripts/build.sh -DHB_SANITIZE=ON -DHB_BUILD_BENCHMARKS=OFF \
  "-DCMAKE_CXX_FLAGS_DEBUG=-g -O1" "$@"
# halt_on_error: a UBSan report fails the test instead of scrolling past; scripts/lsan.supp
# names the leaks that are third-party caches, not ours; print_suppressions=0 keeps LSan's
# count of them off stderr, which tests that read a program's whole output would see. Tests labelled
# `slow` (many-seed Monte-Carlo, real-time browser runs) check statistics or timing, not
# memory: the first pass ran them, so the sanitizer pass, several times slower, leaves them out.
ASAN_OPTIONS=detect_leaks=1:abort_on_error=0 UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 \
  LSAN_OPTIONS=suppressions=$(pwd)/scripts/lsan.supp:print_suppressions=0 \
  ctest --test-dir "$asan_dir" --output-on-failure -j"$jobs" --timeout 600 -LE slow
