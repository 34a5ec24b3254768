#!/usr/bin/env bash
# Generates the man page of bench with help2man: OUT (roff) and OUT.gz (what is installed).
#   make-man.sh HELP2MAN BENCH SOURCE_DIR OUT
# help2man reads `bench --help` and `bench --version`; commands.pl adds every command's
# `bench help CMD`; bench.h2m holds the prose sections. The date is the commit's, so the
# page does not change from one build of the same commit to the next.
set -euo pipefail
help2man=$1 bench=$2 source_dir=$3 out=$4
here=$(cd "$(dirname "$0")" && pwd)
if [ -z "${SOURCE_DATE_EPOCH:-}" ]; then
  SOURCE_DATE_EPOCH=$(git -C "$source_dir" log -1 --format=%ct 2>/dev/null || true)
  [ -n "$SOURCE_DATE_EPOCH" ] || unset SOURCE_DATE_EPOCH
fi
export SOURCE_DATE_EPOCH
perl "$here/commands.pl" "$bench" >"$out.commands.h2m"
# The version without the commit: the footer has room for "helmholtz-bench 0.1.0" only.
version=$("$bench" --version | sed 's/, commit .*//')
"$help2man" --no-info --section=1 --manual="User Commands" --version-string="$version" \
  --name="automated magnetometer calibration on a Helmholtz-coil test bench" \
  --include="$here/bench.h2m" --include="$out.commands.h2m" --output="$out.tmp" "$bench"
mv "$out.tmp" "$out"
gzip -9 -n -c "$out" >"$out.gz.tmp"
mv "$out.gz.tmp" "$out.gz"
