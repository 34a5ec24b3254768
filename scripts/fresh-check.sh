#!/usr/bin/env bash
# Proves that the README's commands work on a machine with nothing but Debian 12's base
# system: builds a clean bookworm root with mmdebstrap (minbase variant) in a temporary
# folder, puts the current commit in it with `git clone` (only committed files), and runs,
# as root in a chroot:
#   (default)     ./scripts/setup.sh && ./scripts/test.sh
#   --first       ./scripts/setup.sh && ./scripts/bench run recipes/hmr2300-paper.json
#   --deb         builds the .deb on this machine (scripts/package.sh), then in
#                 the clean root: apt-get install ./helmholtz-bench_*.deb, and
#                 bench run /usr/share/helmholtz-bench/recipes/hmr2300-paper.json
# Options:
#   --skip-sanitize    run the tests with HB_SKIP_SANITIZE=1 (default mode only)
#   --deb-file FILE    with --deb: install FILE instead of building a package
#   --with "PKG ..."   apt-get install these packages before setup.sh (to try an addition
#                      to setup.sh before making it; the check then proves less)
#   --keep             keep the root (and print where) instead of removing it
#   --workdir DIR      make the temporary folder under DIR (default: /var/tmp)
# Needs root (mmdebstrap, mount, chroot), the Debian package mmdebstrap and network access to
# the Debian mirror. Prints PASS or FAIL with the duration; exit status 0 on PASS. The full
# default mode builds everything twice (plain and sanitized) and takes tens of minutes.
set -euo pipefail
cd "$(dirname "$0")/.."
repo=$(pwd)

usage() {
  sed -n '2,/^set -euo/p' "$0" | sed '$d; s/^# \{0,1\}//' >&2
  exit "$1"
}
mode=tests skip_sanitize=0 keep=0 deb_file="" with="" workdir=/var/tmp
while [ $# -gt 0 ]; do
  case $1 in
    --first) mode=first ;;
    --deb) mode=deb ;;
    --deb-file) mode=deb deb_file=$(realpath "${2:?--deb-file needs a file}"); shift ;;
    --skip-sanitize) skip_sanitize=1 ;;
    --with) with=${2:?--with needs a package list}; shift ;;
    --keep) keep=1 ;;
    --workdir) workdir=${2:?--workdir needs a folder}; shift ;;
    -h | --help) usage 0 ;;
    *) echo "fresh-check: unknown argument '$1'" >&2; usage 2 ;;
  esac
  shift
done

say() { echo "fresh-check: $*" >&2; }
[ "$(id -u)" -eq 0 ] || { say "must run as root (mmdebstrap, mount and chroot)"; exit 2; }
for tool in mmdebstrap:mmdebstrap git:git chroot:coreutils mount:mount; do
  command -v "${tool%%:*}" >/dev/null ||
    { say "'${tool%%:*}' not found: install the Debian package ${tool#*:}"; exit 2; }
done

start=$(date +%s)
commit=$(git rev-parse HEAD)
label="mode $mode"
[ "$skip_sanitize" = 0 ] || label="$label, sanitizer pass skipped"
[ -z "$with" ] || label="$label, with $with"
work=$(mktemp -d "$workdir/hb-fresh-check.XXXXXX")
root=$work/root
mounted=()
result=""
child=""

elapsed() {
  local s=$(($(date +%s) - start))
  printf '%dm%02ds' $((s / 60)) $((s % 60))
}

# The processes whose root is the chroot's: only ever ones this script started there.
in_root_pids() {
  local p
  for p in /proc/[0-9]*; do
    [ "$(readlink "$p/root" 2>/dev/null)" != "$root" ] || echo "${p#/proc/}"
  done
}

# Every exit: stop what still runs in the root, unmount, remove the folder (unless --keep or
# something is still mounted there: removing it then would reach into the host's /dev).
cleanup() {
  local rc=$? pids i left
  trap - EXIT INT TERM
  set +e
  # The long steps run in the background (see in_background); one may still run.
  if [ -n "$child" ] && kill -TERM "$child" 2>/dev/null; then
    wait "$child"
  fi
  pids=$(in_root_pids)
  if [ -n "$pids" ]; then
    # shellcheck disable=SC2086 # one argument per process id
    kill -TERM $pids 2>/dev/null
    sleep 2
    pids=$(in_root_pids)
    # shellcheck disable=SC2086
    [ -z "$pids" ] || kill -KILL $pids 2>/dev/null
  fi
  for ((i = ${#mounted[@]} - 1; i >= 0; i--)); do
    umount "${mounted[i]}" 2>/dev/null || umount -l "${mounted[i]}" || true
  done
  left=$(awk -v r="$root" 'index($2, r) == 1 { print $2 }' /proc/self/mounts)
  if [ -n "$left" ]; then
    say "still mounted, not removing $work: $left"
  elif [ "$keep" = 1 ]; then
    say "kept the root: $root (enter it with: chroot $root; mount /proc, /dev, /dev/pts first for tests)"
  else
    rm -rf --one-file-system "$work"
  fi
  if [ -z "$result" ]; then
    result=FAIL
    [ "$rc" -ne 0 ] || rc=1
  fi
  echo "fresh-check ($label, commit ${commit:0:12}): $result in $(elapsed)"
  exit "$rc"
}
trap cleanup EXIT
trap 'say "interrupted"; exit 130' INT TERM

# in_background COMMAND...: runs COMMAND and returns its status. In the background, so that a
# SIGTERM to this script is acted on at once (bash runs traps only between commands, and
# `wait` is one it interrupts).
in_background() {
  local rc=0
  "$@" &
  child=$!
  wait "$child" || rc=$?
  child=""
  return "$rc"
}

if [ -n "$(git status --porcelain --untracked-files=no)" ]; then
  say "warning: uncommitted changes are not part of the check (it uses commit ${commit:0:12})"
fi

if [ "$mode" = deb ] && [ -z "$deb_file" ]; then
  # The package of this working tree, built as a user would (docs/install.md).
  say "building the .deb on this machine (scripts/package.sh, in ${BUILD_DIR:-build})"
  deb_file=$(scripts/package.sh "$work/deb")
fi

# A clean bookworm: Essential and Priority:required packages and apt. The mirror is
# deb.debian.org (with bookworm-updates and bookworm-security). Release files are not
# refused for being old, as on this machine's apt: the mirror may serve a snapshot.
say "bootstrapping bookworm (minbase) in $root"
in_background mmdebstrap --variant=minbase --include=ca-certificates \
  --aptopt='Acquire::Check-Valid-Until "false"' \
  bookworm "$root" </dev/null >&2
say "root ready after $(elapsed)"
[ -s "$root/etc/resolv.conf" ] || cp /etc/resolv.conf "$root/etc/resolv.conf"

# The tests use pseudo-terminals (/dev/pts) and /proc.
mount_in_root() {
  mount "$@"
  mounted+=("${*: -1}")
}
mount_in_root -t proc proc "$root/proc"
mount_in_root --bind /sys "$root/sys"
mount_in_root --bind /dev "$root/dev"
mount_in_root --bind /dev/pts "$root/dev/pts"
if mountpoint -q /dev/shm; then mount_in_root --bind /dev/shm "$root/dev/shm"; fi

in_root() {
  local env=(HOME=/root PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin)
  [ "$skip_sanitize" = 1 ] && env+=(HB_SKIP_SANITIZE=1)
  in_background chroot "$root" /usr/bin/env -i "${env[@]}" /bin/bash -c "$1"
}
if [ -n "$with" ]; then
  say "installing the extra packages: $with"
  in_root "apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $with"
fi

case $mode in
  tests | first)
    git clone --quiet --no-hardlinks "$repo" "$root/src/helmholtz-bench"
    git -C "$root/src/helmholtz-bench" checkout --quiet --detach "$commit"
    if [ "$mode" = tests ]; then
      command='./scripts/setup.sh && ./scripts/test.sh'
    else
      command='./scripts/setup.sh && ./scripts/bench run recipes/hmr2300-paper.json'
    fi
    say "running in the root, in /src/helmholtz-bench: $command"
    in_root "cd /src/helmholtz-bench && $command"
    ;;
  deb)
    cp "$deb_file" "$root/tmp/"
    deb=/tmp/$(basename "$deb_file")
    say "installing $(basename "$deb_file") in the root with apt-get, then running the paper recipe"
    in_root "set -e
      apt-get update -qq
      DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $deb
      if ldd /usr/bin/bench /usr/lib/helmholtz-bench/libhb_central.so | grep 'not found'; then exit 1; fi
      bench --version
      mkdir /tmp/run && cd /tmp/run
      bench run /usr/share/helmholtz-bench/recipes/hmr2300-paper.json
      ls bench.db reports/SIM-0001/SIM-0001_*.md reports/SIM-0001/SIM-0001_*.html reports/SIM-0001/SIM-0001_*.json reports/SIM-0001/SIM-0001_*.pdf
      . /usr/share/bash-completion/completions/bench
      COMP_WORDS=(bench r) COMP_CWORD=1; _bench; echo \"completion of 'bench r': \${COMPREPLY[*]}\"
      [ \${#COMPREPLY[@]} -gt 0 ]"
    ;;
esac
result=PASS
