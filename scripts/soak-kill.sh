#!/usr/bin/env bash
# The kill -9 soak: the suite's kill test with N kills instead
# of 24 (default 200), same schedule and checks (tests/e2e/test_resume.cpp documents the
# distribution of kill times), then its figures: kills, where they landed, integrity, found
# interrupted, resumes ok, and the largest parameter difference from an uninterrupted run of
# the same seed in units of sqrt(2)*sigma (calib/design.hpp), which must stay <= 5.
#   scripts/soak-kill.sh [N]      BUILD_DIR (default ./build) must hold a built test_e2e.
set -euo pipefail
cd "$(dirname "$0")/.."
kills=${1:-200}
build_dir=${BUILD_DIR:-build}
exe="$build_dir/bin/test_e2e"
if [ ! -x "$exe" ]; then
  echo "soak-kill: $exe not found: build first (scripts/build.sh, or set BUILD_DIR)" >&2
  exit 2
fi
log=$(mktemp)
trap 'rm -f "$log"' EXIT
start=$(date +%s)
status=0
HB_KILLS=$kills "$exe" \
  --gtest_filter='KillResume.ARunKilledAtRandomMomentsIsFoundInterruptedAndResumesToTheSameCalibration' \
  >"$log" 2>&1 || status=$?
grep -E 'Failure|Expected|Which is|actual' "$log" | head -40 || true
echo "soak-kill: $(grep -o 'kill -9 figures: .*' "$log" || echo 'no figures: the test did not finish')"
echo "soak-kill: $(( $(date +%s) - start )) s, $([ "$status" = 0 ] && echo PASS || echo FAIL)"
exit "$status"
