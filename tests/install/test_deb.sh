#!/usr/bin/env bash
# The Debian package: cpack builds it into a temporary folder; its control fields are set,
# Depends (from dpkg-shlibdeps) names the package of every library bench links; it holds
# exactly the installed files, owned by root; the bench extracted from it runs the paper
# recipe extracted with it.
#   test_deb.sh BUILD_DIR SOURCE_DIR VERSION
set -euo pipefail
build=$1 src=$2 version=$3
# shellcheck source=tests/install/common.sh
. "$(dirname "$0")/common.sh"
need cpack cmake
need dpkg-deb dpkg
need dpkg-shlibdeps dpkg-dev
need file file
need ldd libc-bin
need readelf binutils
make_tmp

cpack -G DEB --config "$build/CPackConfig.cmake" -B "$tmp/out" >"$tmp/cpack.log" 2>&1 ||
  { cat "$tmp/cpack.log" >&2; fail "cpack -G DEB failed"; }
arch=$(dpkg --print-architecture)
deb=$tmp/out/helmholtz-bench_${version}_$arch.deb
[ -f "$deb" ] || fail "cpack wrote no $(basename "$deb"): $(ls "$tmp/out")"

field() { dpkg-deb -f "$deb" "$1"; }
dpkg-deb -I "$deb" >"$tmp/info" || fail "dpkg-deb -I cannot read the package"
[ "$(field Package)" = helmholtz-bench ] || fail "Package is '$(field Package)'"
[ "$(field Version)" = "$version" ] || fail "Version is '$(field Version)', the project's is $version"
[ "$(field Architecture)" = "$arch" ] || fail "Architecture is '$(field Architecture)'"
[ "$(field Section)" = science ] || fail "Section is '$(field Section)'"
[[ $(field Maintainer) =~ ^[^\<]+\ \<[^\>@]+@[^\>]+\>$ ]] || fail "Maintainer is '$(field Maintainer)'"
[ "$(field Description | wc -l)" -ge 2 ] || fail "Description has no long description"
depends=$(field Depends)
[ -n "$depends" ] || fail "no Depends (dpkg-shlibdeps did not run? see: $(grep -i shlibdeps "$tmp/cpack.log"))"
# The package names in Depends, one per line.
dep_names=$(tr ',' '\n' <<<"$depends" | sed -E 's/^ *([^ (]+).*/\1/')
for p in libmodbus5 libsqlite3-0 libpq5; do
  grep -qx "$p" <<<"$dep_names" || fail "Depends lacks $p: $depends"
done

# The files: the same as an installation under /usr, all root's.
dpkg-deb -c "$deb" >"$tmp/contents" || fail "dpkg-deb -c cannot list the package"
listed=$(awk '$1 !~ /^d/ { print $6 }' "$tmp/contents" | sed 's|^\./usr/||' | LC_ALL=C sort)
missing=$(comm -23 <(expected_files "$src") <(echo "$listed"))
[ -z "$missing" ] || fail "dpkg-deb -c lacks: $(oneline "$missing")"
extra=$(comm -13 <(expected_files "$src") <(echo "$listed"))
[ -z "$extra" ] || fail "the package holds unexpected files: $(oneline "$extra")"
! awk '$2 != "root/root"' "$tmp/contents" | grep -q . ||
  fail "files not owned by root/root: $(awk '$2 != "root/root" { print $6 }' "$tmp/contents" | head -3)"

dpkg-deb -x "$deb" "$tmp/root" || fail "dpkg-deb -x failed"
check_tree "$tmp/root/usr" "$src"
bench=$tmp/root/usr/bin/bench
file "$bench" | grep -q ', stripped' || fail "usr/bin/bench is not stripped: $(file -b "$bench")"
module=$tmp/root/usr/lib/helmholtz-bench/libhb_central.so
file "$module" | grep -q ', stripped' || fail "the central-store module is not stripped: $(file -b "$module")"
check_version "$bench" "$version"
check_central_module "$bench"

# Every library bench and its central-store module need (their NEEDED entries; the libraries
# those need are their packages' business) belongs to a package Depends names.
for elf in "$bench" "$module"; do
  ldd "$elf" >"$tmp/ldd" || fail "ldd $elf failed"
  while read -r soname; do
    lib=$(awk -v so="$soname" '$1 == so && $2 == "=>" { print $3 }' "$tmp/ldd")
    [ -n "$lib" ] || fail "$elf needs $soname, which ldd does not find"
    owner=""
    for path in "$lib" "$(readlink -f "$lib")" "${lib#/usr}" "/usr$lib"; do
      owner=$(dpkg-query -S "$path" 2>/dev/null | head -n 1 | cut -d: -f1) && [ -n "$owner" ] && break
    done
    [ -n "$owner" ] || fail "no Debian package owns $lib, which $elf needs"
    grep -qx "$owner" <<<"$dep_names" || fail "$elf needs $lib of $owner, which Depends lacks: $depends"
  done < <(readelf -d "$elf" | sed -n 's/.*(NEEDED).*\[\(.*\)\]/\1/p')
  if grep -q 'not found' "$tmp/ldd"; then
    fail "$elf links libraries not found: $(grep 'not found' "$tmp/ldd")"
  fi
done

check_paper_run "$bench" "$tmp/root/usr/share/helmholtz-bench/recipes/hmr2300-paper.json" "$tmp/run"
echo "deb OK: $(basename "$deb"), $(du -k "$deb" | cut -f1) kB; Depends: $depends"
