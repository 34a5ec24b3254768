#!/usr/bin/env bash
# `cmake --install` into a temporary prefix: every file is where docs/install.md says and
# nothing else is; the installed bench has the version and commit; the man page renders
# without warnings and documents every command and option; the installed bench runs the
# installed paper recipe.
#   test_install_tree.sh BUILD_DIR SOURCE_DIR VERSION
set -euo pipefail
build=$1 src=$2 version=$3
# shellcheck source=tests/install/common.sh
. "$(dirname "$0")/common.sh"
need cmake cmake
need groff groff-base
need readelf binutils
make_tmp
prefix=$tmp/prefix

cmake --install "$build" --prefix "$prefix" >"$tmp/install.log" 2>&1 ||
  { cat "$tmp/install.log" >&2; fail "cmake --install $build failed"; }
check_tree "$prefix" "$src"
! readelf -d "$prefix/bin/bench" | grep -Eq 'R(UN)?PATH' ||
  fail "the installed bin/bench has an RPATH: $(readelf -d "$prefix/bin/bench" | grep -E 'R(UN)?PATH')"
check_version "$prefix/bin/bench" "$version"
check_central_module "$prefix/bin/bench"

# The man page: groff with all warnings must be silent, and the text must hold a section per
# command with each of the command's options.
gzip -t "$prefix/share/man/man1/bench.1.gz" || fail "bench.1.gz is not a valid gzip file"
warnings=$(gzip -dc "$prefix/share/man/man1/bench.1.gz" | groff -man -Tutf8 -ww -z 2>&1) ||
  fail "groff failed on bench.1: $warnings"
[ -z "$warnings" ] || fail "groff warns on bench.1: $warnings"
gzip -dc "$prefix/share/man/man1/bench.1.gz" | groff -man -Tascii -P-cbou 2>/dev/null >"$tmp/bench.txt"
for heading in NAME SYNOPSIS DESCRIPTION OPTIONS COMMANDS; do
  grep -q "^$heading" "$tmp/bench.txt" || fail "bench.1 has no $heading section"
done
commands=$("$prefix/bin/bench" --help | sed -n '/^Subcommands:/,/^$/p' | awk 'NR > 1 && NF { print $1 }')
[ -n "$commands" ] || fail "no Subcommands in 'bench --help'"
for cmd in $commands; do
  # The command's section: from its heading to the next heading.
  section=$(awk -v h="   bench $cmd" '$0 == h { on = 1; next } on && /^(   )?[^ ]/ { exit } on' "$tmp/bench.txt")
  [ -n "$section" ] || fail "bench.1 has no section 'bench $cmd'"
  for opt in $("$prefix/bin/bench" help "$cmd" | grep -E '^  -' | awk '{ print $1 }' | tr ',' ' '); do
    grep -qE -- "(^|[^-[:alnum:]])$opt([^-[:alnum:]]|\$)" <<<"$section" || fail "bench.1, section 'bench $cmd', does not mention $opt"
  done
done

check_paper_run "$prefix/bin/bench" "$prefix/share/helmholtz-bench/recipes/hmr2300-paper.json" "$tmp/run"
echo "install tree OK: $(wc -l < <(expected_files "$src")) files under the prefix, $(wc -w <<<"$commands") commands in bench.1"
