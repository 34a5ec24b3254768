#!/usr/bin/env bash
# The bash completion against the program's help: for every command `bench --help` lists,
# it offers exactly the options `bench help CMD` lists, each option's CLI11 choices, and
# files, JSON files or folders where the help says so.
#   test_completion.sh BENCH COMPLETION_SCRIPT
set -euo pipefail
bench=$(cd "$(dirname "$1")" && pwd)/$(basename "$1") script=$2
# shellcheck source=tests/install/common.sh
. "$(dirname "$0")/common.sh"
make_tmp
# shellcheck source=/dev/null
. "$script"
declare -F _bench >/dev/null || fail "$script defines no _bench"
[[ $(complete -p bench 2>/dev/null) == *"-F _bench"* ]] || fail "$script does not register _bench for bench"

# offered WORD...: what the completion offers for the command line WORD... (the last word is
# the one being completed), sorted, one per line.
offered() {
  COMP_WORDS=("$bench" "$@")
  COMP_CWORD=$#
  COMP_LINE="${COMP_WORDS[*]}"
  COMP_POINT=${#COMP_LINE}
  COMPREPLY=()
  _bench
  [ ${#COMPREPLY[@]} -eq 0 ] || printf '%s\n' "${COMPREPLY[@]}" | LC_ALL=C sort -u
}
sorted() { tr ' ' '\n' | grep . | LC_ALL=C sort -u || true; }
# expect WANT WORD...: the completion of WORD... is WANT (space separated).
expect() {
  local want got
  want=$(sorted <<<"$1")
  shift
  got=$(offered "$@")
  [ "$got" = "$want" ] ||
    fail "bench $* <TAB>: offered '$(oneline "$got")', expected '$(oneline "$want")'"
}

# The commands, read here from `bench --help` independently of the completion's own parsing.
commands=$("$bench" --help | sed -n '/^Subcommands:/,/^$/p' | awk 'NR > 1 && NF { print $1 }')
for c in run resume check runs show report correct fit sim help; do
  grep -qx "$c" <<<"$commands" || fail "'bench --help' does not list the command $c"
done
expect "$commands" ""
expect "$(grep '^r' <<<"$commands")" r
expect "$commands" help ""
expect "$("$bench" --help | grep -E '^  -' | awk '{ print $1 }' | tr ',' ' ')" -

cd "$tmp"
touch a.json b.txt c.csv
mkdir sub
noptions=0
for cmd in $commands; do
  help=$("$bench" help "$cmd")
  options=$(grep -E '^  -' <<<"$help" | awk '{ print $1 }' | tr ',' ' ')
  [ -n "$options" ] || fail "'bench help $cmd' lists no options"
  expect "$options" "$cmd" -
  expect "$(tr ' ' '\n' <<<"$options" | grep '^--')" "$cmd" --
  noptions=$((noptions + $(wc -w <<<"$options")))
  # Every option with choices (TEXT:{a,b}) offers them, also after --opt= and after a flag.
  while read -r opt choices; do
    expect "${choices//,/ }" "$cmd" "$opt" ""
    expect "${choices//,/ }" "$cmd" "$opt" = ""
  done < <(sed -nE 's/^  (-[^ ]*,)?(--[^ ]+) [A-Z]+:\{([^}]*)\}.*/\2 \3/p' <<<"$help")
  # Files for the database, JSON files for configurations.
  if grep -qE '^  --db ' <<<"$help"; then
    expect "a.json b.txt c.csv sub" "$cmd" --db ""
    expect "b.txt" "$cmd" --db = b
  fi
  if grep -qE '^  --config ' <<<"$help"; then
    expect "a.json sub" "$cmd" --config ""
  fi
done
expect "a.json sub" run ""
expect "a.json sub" check ""
expect "a.json sub" run --yes ""
expect "a.json sub" run --seed 3 ""
expect "sub" run --report-dir ""
expect "c.csv sub" correct --in ""
expect "a.json sub" correct --calibration ""
expect "" show ""
# Once the positionals are given: the options.
expect "$("$bench" help run | grep -E '^  -' | awk '{ print $1 }' | tr ',' ' ')" run a.json ""
echo "completion OK: $(wc -w <<<"$commands") commands, $noptions options"
