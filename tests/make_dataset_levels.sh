#!/usr/bin/env bash
# sdv_make_dataset refuses data that miss their level (issue 14, bad input): it writes them (hours
# of training are not thrown away), names the dataset, the level it reached and the one it was made
# for, and exits 1. Medium data are judged against their target; a MuJoCo medium-replay, whose
# level is not steered, against D4RL v2's medium-replay level. Tiny runs (seconds).
# usage: make_dataset_levels.sh BIN_DIR WORK_DIR
set -uo pipefail
bin=$1 work=$2
rm -rf "$work"
mkdir -p "$work"
make=$bin/sdv_make_dataset
pass=0 failures=0
fail() { echo "FAIL: $1"; failures=$((failures + 1)); }

# expect_miss LABEL DATASET NEEDLE... -- ARGS: exit 1, DATASET and every NEEDLE in the message, and
# (in builds with HDF5, where sdv_dataset_info exists) DATASET.hdf5 still written and loadable.
expect_miss() {
  local label=$1; shift
  local needles=()
  while [[ $1 != -- ]]; do needles+=("$1"); shift; done
  shift
  local out=$work/$pass-$failures
  timeout 120 "$make" --out "$out" "$@" >"$out.stdout" 2>"$out.stderr"
  local rc=$? msg
  msg=$(<"$out.stderr")
  if [[ $rc -ne 1 ]]; then fail "$label: exit code $rc, expected 1; stderr: $msg"; return; fi
  for n in "${needles[@]}"; do
    [[ $msg == *"$n"* ]] || { fail "$label: the message does not name '$n': $msg"; return; }
  done
  if [[ -x $bin/sdv_dataset_info ]] && ! "$bin/sdv_dataset_info" "$out/${needles[0]}.hdf5" > /dev/null 2>&1; then
    fail "$label: $out/${needles[0]}.hdf5 was not written (or does not load)"; return
  fi
  pass=$((pass + 1)); echo "ok: $label"
}

# Pendulum's medium target 50, judged on the stochastic policy (--target-band), is out of reach in
# 300 steps.
expect_miss "pendulum medium short of its target" "pendulum-medium" "the data's level" "of the target 50" -- \
  --env pendulum --kind medium --target-band 1 --max-train-steps 300 --steps 300 --hidden 16

if "$make" --help | grep -e "--env " | grep -q "hopper"; then  # the --env line: built with MuJoCo
  # 2000 steps of SAC: a replay far under D4RL v2's hopper-medium-replay level (15.0).
  expect_miss "hopper medium-replay far from D4RL's level" "hopper-medium-replay" "of D4RL v2's 15" \
    "another --seed" -- \
    --env hopper --kind medium-replay --max-train-steps 2000 --start-steps 1000 --steps 2000 --hidden 16
  # Outside the D4RL-level mode (--target-band 0) the replay is shown against D4RL's, not refused.
  out=$work/control
  if timeout 120 "$make" --out "$out" --env hopper --kind medium-replay --target-band 0 --max-train-steps 2000 \
       --start-steps 1000 --steps 2000 --hidden 16 >"$out.stdout" 2>"$out.stderr" &&
     grep -q "hopper-medium-replay: level .* against D4RL v2's 15.0 (.*NOT within" "$out.stdout"; then
    pass=$((pass + 1)); echo "ok: --target-band 0 shows the replay's level beside D4RL's and exits 0"
  else
    fail "--target-band 0 control: $(tail -c 400 "$out.stderr") $(tail -n 3 "$out.stdout")"
  fi
else
  echo "skipped: the MuJoCo cases (no MuJoCo in this build)"
fi

echo "$pass passed, $failures failed"
[[ $failures -eq 0 && $pass -gt 0 ]]
