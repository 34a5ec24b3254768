# shellcheck shell=bash
# Shared by the install tests (sourced): failing with one line, required tools, a temp folder
# removed on exit, and the list of files an installation must hold.

fail() {
  echo "FAIL: $*" >&2
  exit 1
}

# oneline TEXT: TEXT's lines joined with spaces, for a message.
oneline() {
  tr '\n' ' ' <<<"$1" | sed 's/ *$//'
}

# need TOOL PACKAGE: fails naming the Debian package when TOOL is missing.
need() {
  command -v "$1" >/dev/null 2>&1 || fail "'$1' not found: install the Debian package $2"
}

# Sets tmp to a new folder, removed when the test exits.
make_tmp() {
  tmp=$(mktemp -d "${TMPDIR:-/tmp}/hb-install-test.XXXXXX")
  trap 'rm -rf "$tmp"' EXIT
}

# expected_files SOURCE_DIR: every file an installation holds, relative to the prefix, sorted.
expected_files() {
  local src=$1 f
  {
    echo bin/bench
    echo lib/helmholtz-bench/libhb_central.so
    for f in "$src"/recipes/*.json; do echo "share/helmholtz-bench/recipes/${f##*/}"; done
    echo share/doc/helmholtz-bench/README.md
    (cd "$src" && find docs -type f) | sed 's|^|share/doc/helmholtz-bench/|'
    echo share/man/man1/bench.1.gz
    echo share/bash-completion/completions/bench
  } | LC_ALL=C sort
}

# source_of SOURCE_DIR REL: the repository file REL (from expected_files) is installed from,
# or nothing for generated files.
source_of() {
  local src=$1 rel=$2
  case $rel in
    share/helmholtz-bench/recipes/*) echo "$src/recipes/${rel##*/}" ;;
    share/doc/helmholtz-bench/*) echo "$src/${rel#share/doc/helmholtz-bench/}" ;;
    share/bash-completion/completions/bench) echo "$src/packaging/bash-completion/bench" ;;
  esac
}

# check_tree ROOT SOURCE_DIR: ROOT holds exactly the expected files, the data files are the
# repository's, and the man page is there (its absence said plainly).
check_tree() {
  local root=$1 src=$2 rel from extra
  [ -f "$root/share/man/man1/bench.1.gz" ] ||
    fail "no man page share/man/man1/bench.1.gz: help2man was missing when cmake configured the build (install the Debian package help2man, then re-run cmake)"
  while read -r rel; do
    [ -f "$root/$rel" ] || fail "not installed: $rel"
    from=$(source_of "$src" "$rel")
    if [ -n "$from" ]; then
      cmp -s "$from" "$root/$rel" || fail "$rel differs from ${from#"$src"/}"
    fi
  done < <(expected_files "$src")
  extra=$(comm -13 <(expected_files "$src") <(cd "$root" && find . \( -type f -o -type l \) | sed 's|^\./||' | LC_ALL=C sort))
  [ -z "$extra" ] || fail "installed but not expected: $(oneline "$extra")"
  [ -x "$root/bin/bench" ] || fail "bin/bench is not executable"
}

# check_central_module BENCH: the installed bench finds its central-store module (it loads it
# for a postgresql:// name): asked for a central store nobody serves, it fails to connect
# (exit 3), not to load the module.
check_central_module() {
  local out rc=0
  out=$("$1" runs --db postgresql://hb@127.0.0.1:1/none 2>&1) || rc=$?
  [ "$rc" = 3 ] || fail "bench runs --db postgresql://… exited $rc, not 3: $out"
  grep -q "cannot connect" <<<"$out" || fail "bench did not reach libpq through its module: $out"
}

# check_version BENCH VERSION: `BENCH --version` prints VERSION and a 12-digit commit.
check_version() {
  local out
  out=$("$1" --version) || fail "$1 --version failed"
  [[ $out =~ ^bench\ \(helmholtz-bench\)\ ${2//./\\.},\ commit\ [0-9a-f]{12}(-dirty)?$ ]] ||
    fail "unexpected --version output: '$out' (want 'bench (helmholtz-bench) $2, commit <12 hex>')"
}

# check_paper_run BENCH RECIPE DIR: runs the paper recipe in the empty folder DIR, as a user
# would; it passes and writes bench.db and the reports there.
check_paper_run() {
  local bench=$1 recipe=$2 dir=$3 rc=0 f
  mkdir -p "$dir"
  (cd "$dir" && "$bench" run "$recipe" --quiet >run.log 2>&1) || rc=$?
  if [ "$rc" -ne 0 ]; then
    tail -n 20 "$dir/run.log" >&2
    fail "'bench run $recipe' exited $rc"
  fi
  [ -s "$dir/bench.db" ] || fail "'bench run' did not write bench.db in the current folder"
  local ext found
  for ext in pdf html md json; do
    found=$(find "$dir/reports/SIM-0001" -name "SIM-0001_*.$ext" -size +0 2>/dev/null | head -n 1)
    [ -n "$found" ] || fail "'bench run' did not write the .$ext report under reports/SIM-0001"
  done
}
