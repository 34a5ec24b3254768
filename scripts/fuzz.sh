#!/usr/bin/env bash
# Builds the libFuzzer targets (clang, ASan + UBSan) into ./build-fuzz and runs each for N
# seconds (default 120) on a copy of its seed corpus, so the committed seeds stay seeds.
# Fails on any finding: a crash, a leak, a sanitizer report, a timeout or an uncaught
# exception. Usage: scripts/fuzz.sh [seconds-per-target] [target...]
#   FUZZ_JOBS=2   runs two targets at a time (each uses one core)
#   BUILD_DIR     defaults to build-fuzz
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-120}
shift || true
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(fuzz_json fuzz_csv fuzz_recipe fuzz_config fuzz_hmr2300_frames fuzz_modbus_decode)
build_dir=${BUILD_DIR:-build-fuzz}
jobs=${FUZZ_JOBS:-1}

CC=clang CXX=clang++ cmake -S . -B "$build_dir" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DHB_FUZZ=ON -DHB_BUILD_TESTS=OFF -DHB_BUILD_BENCHMARKS=OFF -DHB_WERROR=ON >/dev/null
cmake --build "$build_dir" -j"$(nproc)" --target "${targets[@]}"

work=$(mktemp -d "${TMPDIR:-/tmp}/hb-fuzz.XXXXXX")
echo "fuzz: ${seconds} s per target, work dir $work"

run_one() {
  local t=$1
  local dict=()
  case $t in
    fuzz_json) dict=(-dict=fuzz/json.dict) ;;
    fuzz_recipe) dict=(-dict=fuzz/recipe.dict) ;;
    fuzz_config) dict=(-dict=fuzz/config.dict) ;;
  esac
  mkdir -p "$work/$t/corpus" "$work/$t/artifacts"
  cp fuzz/corpus/"$t"/* "$work/$t/corpus/"
  # halt_on_error and leak detection make every sanitizer report a failing exit.
  ASAN_OPTIONS=detect_leaks=1:halt_on_error=1 UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 \
    "$build_dir/bin/$t" "$work/$t/corpus" "${dict[@]}" -max_total_time="$seconds" -timeout=10 \
    -rss_limit_mb=2048 -max_len=4096 -print_final_stats=1 -artifact_prefix="$work/$t/artifacts/" \
    >"$work/$t/log" 2>&1
}

pids=()
names=()
status=0
wait_all() {
  local i
  for i in "${!pids[@]}"; do
    wait "${pids[$i]}" || { echo "fuzz: ${names[$i]} FAILED (exit $?)" >&2; status=1; }
  done
  pids=()
  names=()
}
for t in "${targets[@]}"; do
  run_one "$t" &
  pids+=($!)
  names+=("$t")
  [ ${#pids[@]} -lt "$jobs" ] || wait_all
done
wait_all

printf '%-22s %12s %10s %8s %s\n' target execs exec/s corpus result
for t in "${targets[@]}"; do
  log=$work/$t/log
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)
  corpus=$(find "$work/$t/corpus" -type f | wc -l)
  if [ -n "$(ls -A "$work/$t/artifacts")" ]; then
    result="FINDING: $(ls "$work/$t/artifacts" | tr '\n' ' ')"
    status=1
  elif grep -q "ERROR: \|runtime error:" "$log"; then
    result="FINDING: see $log"
    status=1
  else
    result=ok
  fi
  printf '%-22s %12s %10s %8s %s\n' "$t" "${execs:-?}" "${rate:-?}" "$corpus" "$result"
done
if [ $status -ne 0 ]; then
  echo "fuzz: findings; logs and reproducers kept in $work" >&2
  exit 1
fi
rm -rf "$work"
