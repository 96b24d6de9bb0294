#!/usr/bin/env bash
# `sdv_sweep table`: one results table from several results folders' results.csv (no runs needed):
#  1. each variant's cell (mean ± std, per seed; partial and diverged runs said as such; a grid's
#     off-protocol rows left out) and each row's bar, measured: met, not met (naming what is
#     short, and what holds), undecided (naming what is not run);
#  2. `--into FILE` writes the table between FILE's marker lines and nothing else, atomically;
#     again, it gives the same file; without the markers it is refused and FILE is unchanged;
#  3. bad input names the file and the row: not JSON, an unknown task / variant / bar key, a
#     missing results.csv, one variant in two folders (exit 2, never a traceback).
# usage: table.sh WORK_DIR
set -euo pipefail
work=$1
here=$(cd "$(dirname "$0")" && pwd)
tool="$here/../../scripts/sdv_sweep"
py=/usr/bin/python3
fail() { echo "FAIL: $*"; exit 1; }
. "$here/work_dir.sh"
fresh_work_dir "$work"
mkdir -p "$work/a" "$work/b"
cd "$work"
head=task,variant,settings,seeds,runs,mean,std,per_seed,paper,d4rl_v2_literature,diverged
cat > a/results.csv <<CSV
$head
hopper-medium,sdv,,3,3,80.0,5.0,0:75.0;1:80.0;2:85.0,,,
hopper-medium,bc,,3,3,50.0,1.0,0:49.0;1:50.0;2:51.0,,,
hopper-medium,sdv-n,,3,3,,,,,,0:epochs=7:last=2.5;1:epochs=9:last=1.0;2:epochs=11:last=-0.2
hopper-medium,sdv,lambda=1,1,1,99.0,,0:99.0,,,
walker2d-medium,sdv,,3,3,74.0,3.0,0:71.0;1:73.0;2:78.0,,,
walker2d-medium,bc,,3,3,72.0,1.0,0:72.0;1:74.0;2:70.0,,,
halfcheetah-medium-replay,sdv,,2,3,46.0,0.5,0:46.0;1:46.0,,,
walker2d-medium-replay,sdv,,3,3,90.0,0.0,0:90.0;1:90.0,,,2:epochs=12:last=30.0
halfcheetah-medium,sdv,,3,3,90.0,0.0,0:90.0;1:90.0,,,2:epochs=1:last=nan
halfcheetah-medium,sdv-n,,0,3,,,,,,0:epochs=8:last=0.7;1:epochs=9:last=0.9
halfcheetah-medium,bc,,0,3,,,,,,
CSV
cat > b/results.csv <<CSV
$head
hopper-medium,td3bc,,1,3,60.0,,0:60.0,,59.3,
CSV
cat > spec.json <<'JSON'
{"variants": ["sdv", "sdv-n", "bc", "td3bc"],
 "rows": [
  {"task": "hopper-medium", "data": "45 (44.3)", "folders": ["a", "b"],
   "bar": {"sdv_at_least": 75, "seeds": 3, "above_on_each_seed": ["sdv-n", "bc"]}},
  {"task": "walker2d-medium", "data": "64 (62.1)", "folders": ["a"],
   "bar": {"sdv_at_least": 75, "seeds": 3, "above_on_each_seed": ["sdv-n", "bc"]}},
  {"task": "halfcheetah-medium-replay", "data": "26.5", "folders": ["a"], "bar": {"sdv_at_least": 45, "seeds": 3}},
  {"task": "walker2d-medium-replay", "folders": ["a"], "bar": {"sdv_at_least": 75, "seeds": 3}},
  {"task": "halfcheetah-medium", "folders": ["a"], "bar": {"sdv_at_least": 75, "seeds": 3}}]}
JSON
$py "$tool" table spec.json > table.md || fail "table exited $?"
cat table.md
row() { grep "^| $1 |" table.md || fail "no row for $1"; }
has() { grep -qF -- "$2" <<< "$(row "$1")" || fail "$1's row lacks: $2"; }
has hopper-medium "| **80.0 ± 5.0** (75.0, 80.0, 85.0) | 3 of 3 diverged (epochs 7, 9, 11) | **50.0 ± 1.0** (49.0, 50.0, 51.0) |"
has hopper-medium "| partial, 1 of 3: **60.0 (1 seed)** |"
has hopper-medium "| 97.0 / 1.9 / 29.0 | 52.9 / 59.3 | **met** |"
! grep -q "99.0" table.md || fail "a grid point (settings lambda=1) came into the protocol's table"
has walker2d-medium "**not met**: SDV 74.0 < 75; under BC on seeds 0, 1; SDV-n not run (unmeasured)"
has walker2d-medium "| not run |"
has halfcheetah-medium-replay "| partial, 2 of 3: **46.0 ± 0.0** (46.0, 46.0) |"
has halfcheetah-medium-replay "| undecided (2 of 3 SDV seeds) |"
has walker2d-medium-replay "| **90.0 ± 0.0** (90.0, 90.0); 1 of 3 diverged (epoch 12) |"
has walker2d-medium-replay "**not met**: SDV 70.0 < 75"
has halfcheetah-medium "**not met**: SDV diverged before its first evaluation on seed 2"
has halfcheetah-medium "| partial, 2 of 3: 2 diverged (epochs 8, 9) |"
has halfcheetah-medium "| partial, 0 of 3 finished |"
echo "table: cells and bars as computed by hand"

# 2. --into
printf '# Title\n\nbefore\n<!-- sdv_sweep table spec.json: rows below are written by `sdv_sweep table spec.json --into` -->\nold rows\n<!-- end of sdv_sweep table -->\nafter\n' > doc.md
$py "$tool" table spec.json --into doc.md
[ "$(head -4 doc.md)" = "$(printf '# Title\n\nbefore\n<!-- sdv_sweep table spec.json: rows below are written by `sdv_sweep table spec.json --into` -->')" ] \
  || fail "--into changed the lines before the table"
[ "$(tail -2 doc.md)" = "$(printf '<!-- end of sdv_sweep table -->\nafter')" ] || fail "--into changed the lines after the table"
! grep -q "old rows" doc.md || fail "--into kept the old rows"
grep -q '^| hopper-medium | 45 (44.3) |.*| \[`a/`\](a/), \[`b/`\](b/) |$' doc.md || fail "--into: no hopper row linking its folders"
cp doc.md doc1.md
$py "$tool" table spec.json --into doc.md
cmp doc.md doc1.md || fail "--into twice gave another file"
printf 'no markers here\n' > plain.md
set +e; $py "$tool" table spec.json --into plain.md 2> err.txt; rc=$?; set -e
[ $rc = 2 ] && grep -q "expected one line" err.txt && [ "$(cat plain.md)" = "no markers here" ] \
  || fail "--into without markers: exit $rc, $(cat err.txt)"
echo "table: --into writes between the markers only, the same twice; refused without them"

# 3. bad input: exit 2, a message naming the file and what is wrong
bad() {  # $1 = expected message part; the spec on stdin
  cat > bad.json
  set +e; $py "$tool" table bad.json > /dev/null 2> err.txt; rc=$?; set -e
  [ $rc = 2 ] || fail "bad spec ($1): exit $rc, $(cat err.txt)"
  grep -qF -- "$1" err.txt || fail "bad spec: expected '$1' in: $(cat err.txt)"
  ! grep -q Traceback err.txt || fail "bad spec ($1): a traceback"
}
echo '{"rows": [' | bad "bad.json: not valid JSON"
echo '{"rows": []}' | bad "non-empty list 'rows'"
echo '{"rows": [{"task": "hopper-big", "folders": ["a"]}]}' | bad "rows[0]: unknown task 'hopper-big'"
echo '{"variants": ["sdv", "cql"], "rows": [{"task": "hopper-medium", "folders": ["a"]}]}' | bad "unknown 'cql'"
echo '{"rows": [{"task": "hopper-medium", "folders": ["a"], "bar": {"at_least": 1}}]}' | bad "'bar': unknown key 'at_least'"
echo '{"rows": [{"task": "hopper-medium"}]}' | bad "rows[0]: 'folders' missing"
echo '{"rows": [{"task": "hopper-medium", "folders": ["a"], "bar": 75}]}' | bad "'bar': expected an object, got int"
echo '{"rows": [{"task": "hopper-medium", "folders": ["a"], "bar": {"seeds": "3"}}]}' | bad "'bar': seeds: not a valid value: '3'"
echo '{"rows": [{"task": "hopper-medium", "folders": [3]}]}' | bad "'folders': expected folder names"
echo '{"rows": [{"task": "hopper-medium", "folders": ["a", "c"]}]}' | bad "no $work/c/results.csv"
echo '{"rows": [{"task": "hopper-medium", "folders": ["a", "a"]}]}' | bad "hopper-medium SDV is in both a and a"
set +e; $py "$tool" table missing.json 2> err.txt; rc=$?; set -e
[ $rc = 2 ] && grep -q "missing.json: cannot read it" err.txt || fail "missing spec: exit $rc, $(cat err.txt)"
echo "table: bad input refused, naming the file and the row"
echo "PASS"
