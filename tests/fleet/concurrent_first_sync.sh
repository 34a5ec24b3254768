#!/bin/sh
# Three `bench sync` at once into an empty central store, on a throwaway cluster of
# pg_virtualenv (Debian's postgresql-common), while another session is in the middle of
# creating a table the benches look for: every sync must succeed. A bench that remembered
# the table's absence from its first look took the store the first bench had just made for
# another program's database ("has a table `runs` but no schema_version").
#   concurrent_first_sync.sh BENCH RECIPE
# Exit 77 (skipped) without pg_virtualenv.
set -eu
bench=$1
recipe=$2
command -v pg_virtualenv >/dev/null 2>&1 || { echo "no pg_virtualenv: skipped"; exit 77; }
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
cd "$dir"
for d in a b c; do
  "$bench" run "$recipe" --db $d.db --serial SN-$d --yes --quiet --report-dir reports >/dev/null
done
chmod -R a+rwX "$dir"
cat >trials.sh <<'TRIALS'
#!/bin/sh
fails=0
for t in 1 2 3 4; do
  createdb t$t
  uri="postgresql://$PGUSER@$PGHOST:$PGPORT/t$t"
  printf 'BEGIN;\nCREATE TABLE schema_version (version int);\nSELECT pg_sleep(1.5);\nROLLBACK;\n' |
    psql -q "$uri" >/dev/null &
  sleep 0.5
  for d in a b c; do ("$BENCH" sync --to "$uri" --db $d.db >$d.out 2>$d.err; echo $? >$d.rc) & done
  wait
  for d in a b c; do
    if [ "$(cat $d.rc)" != 0 ]; then fails=$((fails + 1)); echo "trial $t, $d:"; cat $d.err; fi
  done
done
echo "$fails of 12 syncs failed"
[ "$fails" = 0 ]
TRIALS
chmod +x trials.sh
BENCH="$bench" pg_virtualenv ./trials.sh
