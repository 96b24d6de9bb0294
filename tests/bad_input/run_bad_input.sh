#!/usr/bin/env bash
# Bad-input campaign for sdv's programs (Reliability, item 3). Every flag of every program gets
# unknown names, missing values, non-numbers and out-of-range values; the dataset loaders get
# missing, empty, directory, garbage, truncated and malformed files (written by
# sdv_bad_input_files) and datasets whose dimensions disagree with the environment; output paths
# get unwritable locations. Each rejected run must:
#   * exit with code 2 (bad input): not 0, not 1, not a signal, not a timeout (`timeout 60`);
#   * print on stderr a message naming the flag, file or key;
#   * print no sanitizer report, no "terminate called", no training progress on stdout;
#   * return within MAX_SECONDS (default 5): flags are checked before any training starts;
#   * leave no output behind (the --out directory, --csv or --save-policy file it was given).
# A few controls (each program's --help, tiny valid runs) must succeed, so that the rejections
# above are not an artefact of a broken program. Prints the number of cases.
#
# Usage: run_bad_input.sh BIN_DIR WORK_DIR [SDV_BAD_INPUT_FILES]
#   BIN_DIR: where sdv_train, sdv_online_sac, ... are; programs that are absent are skipped.
#   SDV_BAD_INPUT_FILES: the helper that writes malformed HDF5 files (absent without HDF5).
set -uo pipefail

if [[ $# -lt 2 ]]; then
  echo "usage: $0 BIN_DIR WORK_DIR [SDV_BAD_INPUT_FILES]" >&2
  exit 2
fi
bin=$1 work=$2 helper=${3:-}
max_seconds=${MAX_SECONDS:-5}
rm -rf "$work"
mkdir -p "$work/files" "$work/runs"
cases=0 controls=0 failures=0 skipped=0
declare -A per_program

fail() {
  echo "FAIL [$1]: $2" >&2
  failures=$((failures + 1))
}

# reject NAME EXPECT ABSENT PROGRAM ARGS...
#   EXPECT: text stderr must contain (fixed strings; several separated by TABs must all appear);
#   ABSENT: a path that must not exist after the run ("" for none).
# Written to fork little (bash matching, $EPOCHREALTIME): it runs about a thousand times.
crash_re='Sanitizer|runtime error:|terminate called|Segmentation fault|std::bad_alloc|filesystem error'
work_re='generating|training step|models +[0-9]+/|epoch +[0-9]+/|collected|(^|'$'\n'')step '
usecs() { local t=${EPOCHREALTIME/[.,]/}; echo $((10#$t)); }
tail600() { local m=$1; (( ${#m} > 600 )) && m=${m: -600}; printf '%s' "$m"; }
reject() {
  local name=$1 expect=$2 absent=$3 prog=$4
  shift 4
  local exe="$bin/$prog"
  if [[ ! -x $exe ]]; then
    skipped=$((skipped + 1))
    return
  fi
  cases=$((cases + 1))
  per_program[$prog]=$(( ${per_program[$prog]:-0} + 1 ))
  local out="$work/runs/$cases.out" err="$work/runs/$cases.err"
  local t0 t1
  t0=$(usecs)
  timeout 60 "$exe" "$@" >"$out" 2>"$err" </dev/null
  local rc=$?
  t1=$(usecs)
  local ms=$(( (t1 - t0) / 1000 )) label="$prog $name" msg stdout_text needle
  msg=$(<"$err")
  if [[ $rc -eq 124 ]]; then fail "$label" "timed out after 60 s"; return; fi
  if [[ $rc -gt 128 ]]; then fail "$label" "killed by signal $((rc - 128)): $(tail600 "$msg")"; return; fi
  if [[ $rc -ne 2 ]]; then fail "$label" "exit code $rc, expected 2; stderr: $(tail600 "$msg")"; return; fi
  if [[ -z $msg ]]; then fail "$label" "no message on stderr"; return; fi
  local IFS=$'\t'
  for needle in $expect; do
    [[ $msg == *"$needle"* ]] || fail "$label" "message does not contain '$needle': $(tail600 "$msg")"
  done
  unset IFS
  if [[ $msg =~ $crash_re ]]; then fail "$label" "crash-like or unhandled error on stderr: $(tail600 "$msg")"; fi
  stdout_text=$(<"$out")
  if [[ $stdout_text =~ $work_re ]]; then fail "$label" "work started before the input was rejected: ${stdout_text:0:300}"; fi
  if (( ms > max_seconds * 1000 )); then fail "$label" "took ${ms} ms to reject (limit ${max_seconds} s): checked after work started?"; fi
  if [[ -n $absent && -e $absent ]]; then fail "$label" "left output behind: $absent"; fi
  rm -f "$out" "$err"
}

# accept NAME PROGRAM ARGS...: a control that must exit 0.
accept() {
  local name=$1 prog=$2
  shift 2
  [[ -x "$bin/$prog" ]] || return 0
  controls=$((controls + 1))
  local err="$work/runs/control$controls.err"
  timeout 300 "$bin/$prog" "$@" >"$work/runs/control$controls.out" 2>"$err" </dev/null
  local rc=$?
  [[ $rc -eq 0 ]] || fail "$prog $name (control)" "exit code $rc: $(tail -c 600 "$err")"
}

fresh() { echo "$work/runs/new_$((cases + 1))"; }  # an output path the next case must not create

# ---- files -----------------------------------------------------------------------------------
F=$work/files
have_hdf5=0
if [[ -n $helper && -x $helper ]]; then
  if "$helper" "$F" >"$work/helper.log" 2>&1; then have_hdf5=1; else
    fail "sdv_bad_input_files" "could not write the test files: $(tail -c 600 "$work/helper.log")"
  fi
fi
: >"$F/empty.hdf5"
mkdir -p "$F/a_directory.hdf5"
echo "not a dataset" >"$F/plain.txt"
long_value=$(printf 'x%.0s' $(seq 1 20000))

# The output argument of the next case: OUT=(FLAG PATH) with a fresh PATH that the case must not
# create, or OUT=() for programs without output (FLAG "").
OUT=() ABS=""
next_out() {
  if [[ -n $1 ]]; then ABS=$(fresh); OUT=("$1" "$ABS"); else ABS=""; OUT=(); fi
}

# Flags every program shares in form: unknown, single-dash, positional, '--', '--=v'.
generic() {
  local prog=$1 outflag=$2
  next_out "$outflag"; reject "unknown flag" "--bogus" "$ABS" "$prog" "${OUT[@]}" --bogus
  next_out "$outflag"; reject "unknown flag with value" "--bogus" "$ABS" "$prog" "${OUT[@]}" --bogus=3
  next_out "$outflag"; reject "typo of a flag" "--seedz" "$ABS" "$prog" "${OUT[@]}" --seedz 1
  next_out "$outflag"; reject "single dash" "-x" "$ABS" "$prog" "${OUT[@]}" -x
  next_out "$outflag"; reject "positional argument" "stray" "$ABS" "$prog" "${OUT[@]}" stray
  next_out "$outflag"; reject "bare --" "--" "$ABS" "$prog" "${OUT[@]}" --
  next_out "$outflag"; reject "--=value" "--" "$ABS" "$prog" "${OUT[@]}" --=1
  next_out "$outflag"; reject "--help=1" "--help" "$ABS" "$prog" "${OUT[@]}" --help=1
}

# A numeric flag: missing value (last argument), empty, non-numeric, junk suffix, NaN, overflow,
# and the out-of-range values given after the flag name.
numeric() {
  local prog=$1 outflag=$2 flag=$3 v
  shift 3
  next_out "$outflag"; reject "--$flag missing value" "--$flag" "$ABS" "$prog" "${OUT[@]}" "--$flag"
  next_out "$outflag"; reject "--$flag empty" "--$flag" "$ABS" "$prog" "${OUT[@]}" "--$flag="
  next_out "$outflag"; reject "--$flag abc" "--$flag" "$ABS" "$prog" "${OUT[@]}" "--$flag" abc
  next_out "$outflag"; reject "--$flag 1x" "--$flag" "$ABS" "$prog" "${OUT[@]}" "--$flag" 1x
  next_out "$outflag"; reject "--$flag nan" "--$flag" "$ABS" "$prog" "${OUT[@]}" "--$flag" nan
  next_out "$outflag"; reject "--$flag 1e999999" "--$flag" "$ABS" "$prog" "${OUT[@]}" "--$flag" 1e999999
  for v in "$@"; do
    next_out "$outflag"; reject "--$flag $v" "--$flag" "$ABS" "$prog" "${OUT[@]}" "--$flag" "$v"
  done
}

# A string flag with a fixed set of values; EMPTY_OK=1 where "" means "the default".
choice() {
  local prog=$1 outflag=$2 flag=$3 expect=$4 empty_ok=${5:-0}
  next_out "$outflag"; reject "--$flag missing value" "--$flag" "$ABS" "$prog" "${OUT[@]}" "--$flag"
  next_out "$outflag"; reject "--$flag bogus" "$expect" "$ABS" "$prog" "${OUT[@]}" "--$flag" bogus
  next_out "$outflag"; reject "--$flag long" "$expect" "$ABS" "$prog" "${OUT[@]}" "--$flag" "$long_value"
  if [[ $empty_ok -eq 0 ]]; then
    next_out "$outflag"; reject "--$flag empty" "$expect" "$ABS" "$prog" "${OUT[@]}" "--$flag="
  fi
}

# The compute flags (io/compute_flags.hpp): unknown values, bf16 on the Eigen backend. Where this
# build has no oneDNN, or the CPU no bf16, asking for them is refused the same way (exit code 2).
compute_flags() {
  local prog=$1 outflag=$2
  next_out "$outflag"; reject "--precision fp16" "--precision"$'\t'"fp16" "$ABS" "$prog" "${OUT[@]}" --precision fp16
  next_out "$outflag"; reject "--precision empty" "--precision" "$ABS" "$prog" "${OUT[@]}" --precision=
  next_out "$outflag"; reject "--inference-precision int8" "--inference-precision"$'\t'"int8" "$ABS" "$prog" "${OUT[@]}" --inference-precision int8
  next_out "$outflag"; reject "--backend mkl" "--backend"$'\t'"mkl" "$ABS" "$prog" "${OUT[@]}" --backend mkl
  next_out "$outflag"; reject "--backend empty" "--backend" "$ABS" "$prog" "${OUT[@]}" --backend=
  next_out "$outflag"; reject "bf16 on the eigen backend" "--precision"$'\t'"oneDNN" "$ABS" "$prog" "${OUT[@]}" --backend eigen --precision bf16
}

# ---- sdv_train ---------------------------------------------------------------------------------
T=sdv_train
generic $T --out
compute_flags $T --out
numeric $T --out model-steps -1 2.5 99999999999999999999
numeric $T --out batch-size 0 -5 2000000
numeric $T --out alpha 1e7 -1e7 inf
numeric $T --out w-max 0 -1
numeric $T --out model-lr 0 -1e-3 2
numeric $T --out value-lr 0 -1
numeric $T --out expectile 0 1 1.5 -0.5
numeric $T --out gamma 1.5 -0.1 1.0000001
numeric $T --out beta -0.1 2
numeric $T --out value-width 0 70000
numeric $T --out value-depth 0 65
numeric $T --out v-loss-on-min 2 -1
numeric $T --out t-width 0
numeric $T --out t-depth 0 100
numeric $T --out g-width 0
numeric $T --out g-depth 0
numeric $T --out predict-delta 2
numeric $T --out normalize 3
numeric $T --out holdout 1 -0.1 0.995
numeric $T --out log-every 0
numeric $T --out epochs 0 -1
numeric $T --out steps-per-epoch 0
numeric $T --out rollout-batch 0 200000000
numeric $T --out k 0 -1 10001 2.5
numeric $T --out f 1.5 -0.1 1.0001
numeric $T --out lambda -1 -0.001 2e6
numeric $T --out penalty-on-mean 2
numeric $T --out model-buffer 0
numeric $T --out sac-lr 0 -3e-4 1.5
numeric $T --out sac-width 0
numeric $T --out tau -0.1 1.5
numeric $T --out eval-every 0
numeric $T --out eval-episodes 0
numeric $T --out threads 0 257 -1
numeric $T --out checkpoint-every 0 -10
choice $T --out variance "variance"
choice $T --out reward-scaling "reward-scaling"
numeric $T --out reward-scale 0 -0.5 inf
o=$(fresh); reject "--reward-scale with another scaling" "--reward-scaling fixed" "$o" $T --out "$o" --reward-scaling iql --reward-scale 0.3
o=$(fresh); reject "--reward-scaling fixed without a factor" "--reward-scale" "$o" $T --out "$o" --reward-scaling fixed
choice $T --out penalty-norm "--penalty-norm"
choice $T --out variant "variant"
choice $T --out preset "preset" 1
choice $T --out env "environment"
choice $T --out generate "--generate"
for s in a "1,,2" -1 "" "1," ",1" "+1" " 1" "0x10" "1.5" "99999999999999999999999"; do
  o=$(fresh); reject "--seeds '$s'" "--seeds" "$o" $T --out "$o" --seeds "$s"
done
o=$(fresh); reject "--seeds missing value" "--seeds" "$o" $T --out "$o" --seeds
o=$(fresh); reject "--out missing value" "--out" "" $T --out
reject "--out empty" "--out" "" $T --out ""
reject "--out under /proc" "/proc/sdv_bad_input" "/proc/sdv_bad_input" $T --out /proc/sdv_bad_input
reject "--out /proc (exists, unwritable)" "/proc" "" $T --out /proc
reject "--out under a file" "/dev/null/x" "" $T --out /dev/null/x
reject "--out is a file" "$F/plain.txt" "" $T --out "$F/plain.txt"
o=$(fresh); reject "--resume of nothing" "args.txt" "$o" $T --resume "$o"
mkdir -p "$F/resume_ok" "$F/resume_other" "$F/resume_bad_flag" "$F/resume_bad_value"
printf -- '--out\n%s\n' "$F/resume_ok" >"$F/resume_ok/args.txt"
printf -- '--out\n%s\n' "$F/elsewhere" >"$F/resume_other/args.txt"
printf -- '--bogus\n--out\n%s\n' "$F/resume_bad_flag" >"$F/resume_bad_flag/args.txt"
printf -- '--lambda\n-1\n--out\n%s\n' "$F/resume_bad_value" >"$F/resume_bad_value/args.txt"
reject "--resume with other flags" "--resume" "" $T --resume "$F/resume_ok" --epochs 3
reject "--resume, args.txt names another --out" "another output directory" "$F/elsewhere" $T --resume "$F/resume_other"
reject "--resume, args.txt has an unknown flag" "--bogus" "" $T --resume "$F/resume_bad_flag"
reject "--resume, args.txt has a bad value" "--lambda" "" $T --resume "$F/resume_bad_value"
reject "--resume missing value" "--resume" "" $T --resume
o=$(fresh); reject "--models missing value" "--models" "$o" $T --out "$o" --models
o=$(fresh); reject "--models missing file" "$F/absent.bin" "$o" $T --out "$o" --models "$F/absent.bin"
o=$(fresh); reject "--models text file" "$F/plain.txt" "$o" $T --out "$o" --models "$F/plain.txt"
o=$(fresh); reject "--models empty file" "$F/empty.hdf5" "$o" $T --out "$o" --models "$F/empty.hdf5"
o=$(fresh); reject "--models directory" "$F/a_directory.hdf5" "$o" $T --out "$o" --models "$F/a_directory.hdf5"
o=$(fresh); reject "--models with --variant bc" "behaviour cloning" "$o" $T --out "$o" --variant bc --models "$F/plain.txt"
o=$(fresh); reject "--models with --variant td3bc" "TD3+BC), which fits no models" "$o" $T --out "$o" --variant td3bc --models "$F/plain.txt"
o=$(fresh); reject "--dataset missing value" "--dataset" "$o" $T --out "$o" --dataset
o=$(fresh); reject "--dataset missing file" "$F/absent.hdf5" "$o" $T --out "$o" --dataset "$F/absent.hdf5"
o=$(fresh); reject "--dataset empty file" "$F/empty.hdf5" "$o" $T --out "$o" --dataset "$F/empty.hdf5"
o=$(fresh); reject "--dataset directory" "$F/a_directory.hdf5" "$o" $T --out "$o" --dataset "$F/a_directory.hdf5"
o=$(fresh); reject "--dataset text file" "$F/plain.txt" "$o" $T --out "$o" --dataset "$F/plain.txt"
o=$(fresh); reject "--dataset /dev/null" "/dev/null" "$o" $T --out "$o" --dataset /dev/null
if [[ $have_hdf5 -eq 1 ]]; then
  # Every malformed file, through sdv_train and sdv_dataset_info.
  while IFS=$'\t' read -r name path expect; do
    o=$(fresh); reject "--dataset $name" "$path"$'\t'"$expect" "$o" $T --out "$o" --dataset "$path"
  done <"$F/cases.tsv"
  o=$(fresh); reject "dataset obs 5/act 2 for pendulum" "dimensions disagree" "$o" $T --out "$o" --dataset "$F/good-obs5-act2.hdf5"
  o=$(fresh); reject "pendulum dataset for toy-discrete" "dimensions disagree" "$o" $T --out "$o" \
    --env toy-discrete --preset toy-discrete --dataset "$F/good-pendulum.hdf5"
  o=$(fresh); reject "pendulum dataset for toy-continuous" "dimensions disagree" "$o" $T --out "$o" \
    --env toy-continuous --preset toy-continuous --dataset "$F/good-pendulum.hdf5"
  # A valid dataset with each bad output location: rejected before loading it.
  reject "good dataset, --out under /proc" "/proc/sdv_x" "/proc/sdv_x" $T --out /proc/sdv_x --dataset "$F/good-pendulum.hdf5"
  reject "good dataset, --out /proc" "/proc" "" $T --out /proc --dataset "$F/good-pendulum.hdf5"
  reject "good dataset, --out is a file" "plain.txt" "" $T --out "$F/plain.txt" --dataset "$F/good-pendulum.hdf5"
  # A valid dataset with a bad hyperparameter: rejected before loading it, nothing created.
  o=$(fresh); reject "good dataset, --lambda -1" "--lambda" "$o" $T --out "$o" --dataset "$F/good-pendulum.hdf5" --lambda -1
  o=$(fresh); reject "good dataset, --f 2" "--f" "$o" $T --out "$o" --dataset "$F/good-pendulum.hdf5" --f 2
fi

# ---- sdv_make_dataset --------------------------------------------------------------------------
M=sdv_make_dataset
generic $M --out
numeric $M --out steps 0 -1 200000000 1.5
numeric $M --out target-score inf -inf
numeric $M --out expert-target-score inf
numeric $M --out max-train-steps 0 -5
numeric $M --out seed -1 1.5
numeric $M --out threads 0 300
numeric $M --out hidden 0 100000
numeric $M --out start-steps -1
numeric $M --out eval-every 0
numeric $M --out eval-episodes 0 100001
numeric $M --out behavior-episodes 0
numeric $M --out target-band -1 inf
numeric $M --out confirm-episodes 0
numeric $M --out target-episodes 0
numeric $M --out data-tolerance -1
choice $M --out env "environment"
choice $M --out kind "kind"
for k in "random,,medium" "random," "medium,expert,bogus" "ALL"; do
  o=$(fresh); reject "--kind '$k'" "kind" "$o" $M --out "$o" --kind "$k"
done
reject "--out missing value" "--out" "" $M --kind random --out
reject "--out under /proc" "/proc/sdv_mk" "/proc/sdv_mk" $M --out /proc/sdv_mk --kind random --steps 200
reject "--out /proc (exists, unwritable)" "/proc" "" $M --out /proc --kind random --steps 200
reject "--out under a file" "/dev/null/x" "" $M --out /dev/null/x --kind random --steps 200
reject "--out is a file" "plain.txt" "" $M --out "$F/plain.txt" --kind random --steps 200

# ---- sdv_online_sac ----------------------------------------------------------------------------
S=sdv_online_sac
generic $S --csv
compute_flags $S --csv
numeric $S --csv steps 0 -1
numeric $S --csv start-steps -1
numeric $S --csv eval-every 0
numeric $S --csv eval-episodes 0
numeric $S --csv seed -1
numeric $S --csv batch-size 0 -1 2000000
numeric $S --csv lr 0 -3e-4 1.5
numeric $S --csv gamma 1.5 -0.5
numeric $S --csv tau -0.1 2
numeric $S --csv hidden 0
numeric $S --csv buffer 0 1000000000000
numeric $S --csv threads 0 257
choice $S --csv env "environment"
o=$(fresh); reject "--csv under /proc" "--csv" "$o" $S --save-policy "$o" --csv /proc/sdv_x/log.csv
o=$(fresh); reject "--csv is a directory" "--csv" "$o" $S --save-policy "$o" --csv "$F"
o=$(fresh); reject "--csv in a missing directory" "--csv" "$o" $S --save-policy "$o" --csv "$F/no/such/log.csv"
o=$(fresh); reject "--save-policy under /proc" "--save-policy" "$o" $S --csv "$o" --save-policy /proc/sdv_x/p.bin
o=$(fresh); reject "--save-policy is a directory" "--save-policy" "$o" $S --csv "$o" --save-policy "$F"
o=$(fresh); reject "--save-policy in /proc" "--save-policy" "$o" $S --csv "$o" --save-policy /proc/p.bin
o=$(fresh); reject "--save-policy under a file" "--save-policy" "$o" $S --csv "$o" --save-policy /dev/null/p.bin
o=$(fresh); reject "--csv missing value" "--csv" "$o" $S --save-policy "$o" --csv
o=$(fresh); reject "--save-policy missing value" "--save-policy" "$o" $S --csv "$o" --save-policy

# ---- sdv_quickstart ----------------------------------------------------------------------------
Q=sdv_quickstart
generic $Q --out
compute_flags $Q --out
numeric $Q --out seeds 0 101 -1
numeric $Q --out jobs 0 65
numeric $Q --out model-steps -1
numeric $Q --out epochs 0 -2
numeric $Q --out dataset-seed -1
reject "--out under /proc" "/proc/sdv_q" "/proc/sdv_q" $Q --out /proc/sdv_q
reject "--out /proc (exists, unwritable)" "/proc" "" $Q --out /proc
reject "--out under a file" "/dev/null/x" "" $Q --out /dev/null/x
reject "--out empty" "--out" "" $Q --out ""
reject "--out missing value" "--out" "" $Q --out

# ---- sdv_toy -----------------------------------------------------------------------------------
Y=sdv_toy
generic $Y ""
numeric $Y "" seed -1
numeric $Y "" seeds 0 1001
numeric $Y "" dataset-seed -1
numeric $Y "" discrete-std 0 -1 11
numeric $Y "" model-steps -1
numeric $Y "" epochs 0
numeric $Y "" steps-per-epoch 0
numeric $Y "" rollout-batch 0
numeric $Y "" width 0 70000
numeric $Y "" model-lr 0 -1 2
numeric $Y "" lambda -1 2e6
numeric $Y "" alpha 2e6 -2e6
numeric $Y "" f -0.5 1.5
numeric $Y "" threads 0 257
choice $Y "" task "task"
for f in quiet variants penalty-on-mean; do
  reject "--$f=1 (flag with a value)" "--$f" "" $Y "--$f=1"
done

# ---- sdv_dataset_info --------------------------------------------------------------------------
I=sdv_dataset_info
reject "no FILE" "no FILE" "" $I
reject "two FILEs" "more than one FILE" "" $I "$F/a" "$F/b"
reject "unknown option" "--bogus" "" $I --bogus
reject "single dash" "-x" "" $I -x
reject "--json=1" "--json=1" "" $I --json=1 "$F/plain.txt"
reject "missing file" "$F/absent.hdf5" "" $I "$F/absent.hdf5"
reject "empty file" "$F/empty.hdf5" "" $I "$F/empty.hdf5"
reject "directory" "$F/a_directory.hdf5" "" $I "$F/a_directory.hdf5"
reject "text file" "$F/plain.txt" "" $I "$F/plain.txt"
reject "/dev/null" "/dev/null" "" $I /dev/null
reject "long path" "$F/xxxx" "" $I "$F/$long_value"
if [[ $have_hdf5 -eq 1 ]]; then
  while IFS=$'\t' read -r name path expect; do
    reject "$name" "$path"$'\t'"$expect" "" $I "$path"
    reject "$name --json" "$path"$'\t'"$expect" "" $I --json "$path"
  done <"$F/cases.tsv"
fi

# ---- sdv_fit_info ------------------------------------------------------------------------------
FI=sdv_fit_info
generic $FI --json
numeric $FI --json samples 0 -3 2.5
numeric $FI --json policy-steps 0 -3 2.5
numeric $FI --json t-width 0 70000
numeric $FI --json g-depth 0 65
numeric $FI --json predict-delta 2 -1
numeric $FI --json lambda -1 2e6
choice $FI --json variance "independent or dependent"
choice $FI --json reward-scaling "none, iql, maxabs or fixed"
numeric $FI --json reward-scale 0 -2
reject "sdv_fit_info --reward-scaling fixed without a factor" "--reward-scale" "" $FI --reward-scaling fixed
choice $FI --json penalty-norm "l2 or l1"
reject "no --models" "--models" "" $FI --dataset "$F/good-pendulum.hdf5"
reject "no --dataset" "--dataset" "" $FI --models "$F/plain.txt"
reject "--json a directory" "--json" "" $FI --json "$F/a_directory.hdf5" --models "$F/plain.txt" --dataset "$F/plain.txt"
if [[ $have_hdf5 -eq 1 ]]; then
  reject "missing models file" "$F/absent.bin" "" $FI --models "$F/absent.bin" --dataset "$F/good-pendulum.hdf5" --preset pendulum-medium
  reject "text models file" "$F/plain.txt" "" $FI --models "$F/plain.txt" --dataset "$F/good-pendulum.hdf5" --preset pendulum-medium
  reject "unknown preset" "--preset" "" $FI --models "$F/plain.txt" --dataset "$F/good-pendulum.hdf5" --preset bogus
  reject "missing dataset" "$F/absent.hdf5" "" $FI --models "$F/plain.txt" --dataset "$F/absent.hdf5"
fi

# ---- controls ----------------------------------------------------------------------------------
for p in sdv_train sdv_make_dataset sdv_online_sac sdv_quickstart sdv_toy sdv_dataset_info sdv_fit_info; do
  accept "--help" "$p" --help
done
for p in sdv_train sdv_make_dataset sdv_online_sac sdv_quickstart sdv_toy sdv_fit_info sdv_dataset_info; do
  accept "--version" "$p" --version
done
if [[ $have_hdf5 -eq 1 ]]; then
  accept "loads the good file" $I "$F/good-pendulum.hdf5"
  # A tiny valid training run: the output directory is kept and filled.
  ok_out="$work/runs/ok_train/nested"
  accept "tiny run" $T --out "$ok_out" --dataset "$F/good-pendulum.hdf5" --model-steps 20 --log-every 10 \
    --epochs 1 --steps-per-epoch 5 --rollout-batch 10 --eval-episodes 1 --batch-size 16 --value-width 8 \
    --t-width 8 --g-width 8 --sac-width 8 --model-buffer 1000
  [[ ! -x "$bin/$T" || -f "$ok_out/seed0/policy.bin" ]] || fail "$T tiny run (control)" "no $ok_out/seed0/policy.bin"
  # A toy task without --preset runs on its own preset (not "toy-continuous-medium-replay"); and
  # the OpenMP wait policy (examples/wait_policy.hpp): passive where the user set none, theirs where
  # they did, as report.json records it.
  saved_wait=${OMP_WAIT_POLICY-unset} saved_spin=${GOMP_SPINCOUNT-unset}
  unset OMP_WAIT_POLICY GOMP_SPINCOUNT
  accept "toy task, default preset" $T --out "$work/runs/ok_toy" --env toy-continuous --model-steps 20 --log-every 10 \
    --epochs 1 --steps-per-epoch 5 --rollout-batch 10 --eval-episodes 1 --batch-size 16
  OMP_WAIT_POLICY=active accept "toy task, the user's wait policy" $T --out "$work/runs/ok_toy_active" \
    --env toy-continuous --model-steps 20 --epochs 1 --steps-per-epoch 5 --rollout-batch 10 --eval-episodes 1
  [[ $saved_wait == unset ]] || export OMP_WAIT_POLICY=$saved_wait
  [[ $saved_spin == unset ]] || export GOMP_SPINCOUNT=$saved_spin
  if [[ -x "$bin/$T" ]]; then
    grep -q '"omp_wait_policy": "passive"' "$work/runs/ok_toy/report.json" ||
      fail "$T wait policy (control)" "no passive wait policy in report.json: $(grep omp_wait "$work/runs/ok_toy/report.json")"
    grep -q '"omp_wait_policy": "active"' "$work/runs/ok_toy_active/report.json" ||
      fail "$T wait policy (control)" "the user's OMP_WAIT_POLICY=active not kept: $(grep omp_wait "$work/runs/ok_toy_active/report.json")"
  fi
  # Its models reused (phase 1 skipped), and refused where they do not fit.
  tiny=(--dataset "$F/good-pendulum.hdf5" --model-steps 20 --log-every 10 --epochs 1 --steps-per-epoch 5
    --rollout-batch 10 --eval-episodes 1 --batch-size 16 --value-width 8 --t-width 8 --g-width 8 --sac-width 8
    --model-buffer 1000)
  # The reward factor: a fixed one in config.json and report.json; a fitted one (Pendulum's maxabs:
  # 1 / max |r|, not 1) only in report.json.
  accept "tiny run, fixed reward scale" $T --out "$work/runs/ok_scale" "${tiny[@]}" --reward-scale 0.25
  if [[ -x "$bin/$T" ]]; then
    for f in config.json report.json; do
      grep -q '"reward_scale": 0.25,' "$work/runs/ok_scale/seed0/$f" ||
        fail "$T --reward-scale 0.25 (control)" "not in $f: $(grep reward_scale "$work/runs/ok_scale/seed0/$f")"
    done
    grep -q '"reward_scale": null,' "$ok_out/seed0/config.json" ||
      fail "$T fitted reward scale (control)" "config.json: $(grep reward_scale "$ok_out/seed0/config.json")"
    grep -Eq '"reward_scale": [0-9.e+-]+,' "$ok_out/seed0/report.json" && ! grep -q '"reward_scale": 1,' "$ok_out/seed0/report.json" ||
      fail "$T fitted reward scale (control)" "report.json: $(grep reward_scale "$ok_out/seed0/report.json")"
  fi
  if [[ -f "$ok_out/seed0/models.bin" ]]; then
    reuse_out="$work/runs/ok_reuse"
    accept "tiny run from the tiny run's models" $T --out "$reuse_out" "${tiny[@]}" --models "$ok_out/seed0/models.bin"
    [[ -f "$reuse_out/seed0/policy.bin" ]] || fail "$T tiny run from models (control)" "no $reuse_out/seed0/policy.bin"
    o=$(fresh); reject "--models of another width" "architecture in file differs" "$o" $T --out "$o" "${tiny[@]}" --t-width 16 \
      --models "$ok_out/seed0/models.bin"
    o=$(fresh); reject "--models with another target" "another target" "$o" $T --out "$o" "${tiny[@]}" --predict-delta 1 \
      --models "$ok_out/seed0/models.bin"
    o=$(fresh); reject "--models of a policy file" "policy.bin" "$o" $T --out "$o" "${tiny[@]}" \
      --models "$ok_out/seed0/policy.bin"
    # Models fitted to Pendulum's maxabs-scaled rewards, for a run at another scale: T predicts the reward.
    for f in models.bin fit.bin; do
      o=$(fresh); reject "--models ($f) of another reward scale" "another scale" "$o" $T --out "$o" "${tiny[@]}" \
        --reward-scale 0.25 --models "$ok_out/seed0/$f"
    done
    # Pendulum's models for another environment: the shapes, and which --env they were checked for.
    o=$(fresh); reject "--models of another environment" "expects models for --env toy-continuous" "$o" $T --out "$o" \
      "${tiny[@]}" --env toy-continuous --models "$ok_out/seed0/models.bin"
    # Its phase-1 fit through sdv_fit_info, with the run's widths; refused with the preset's.
    fit_args=(--models "$ok_out/seed0/fit.bin" --dataset "$F/good-pendulum.hdf5" --preset pendulum-medium)
    fi_json="$work/runs/fit_info.json"
    accept "the tiny run's fit" $FI "${fit_args[@]}" --t-width 8 --g-width 8 --json "$fi_json"
    [[ ! -x "$bin/$FI" || -f $fi_json ]] || fail "$FI tiny fit (control)" "no $fi_json"
    reject "fit of another width" "architecture in file differs" "" $FI "${fit_args[@]}"
    # The fit on the tiny run's own policy in Pendulum (300 steps: one complete episode and a cut one).
    fp_json="$work/runs/fit_info_policy.json"
    accept "the tiny run's fit on its policy" $FI "${fit_args[@]}" --t-width 8 --g-width 8 \
      --policy "$ok_out/seed0/policy.bin" --policy-steps 300 --json "$fp_json"
    if [[ -x "$bin/$FI" ]]; then
      grep -q '"steps": 300' "$fp_json" 2>/dev/null && grep -q '"episodes": 2' "$fp_json" ||
        fail "$FI --policy (control)" "no policy section with 300 steps in 2 episodes in $fp_json"
    fi
    reject "--policy missing" "$F/absent.bin" "" $FI "${fit_args[@]}" --t-width 8 --g-width 8 --policy "$F/absent.bin"
    reject "--policy of a models file" "not a policy file" "" $FI "${fit_args[@]}" --t-width 8 --g-width 8 \
      --policy "$ok_out/seed0/models.bin"
    reject "--policy in another environment" "dimensions disagree" "" $FI "${fit_args[@]}" --t-width 8 --g-width 8 \
      --policy "$ok_out/seed0/policy.bin" --env toy-continuous
    reject "fit of another reward scale" "another scale" "" $FI "${fit_args[@]}" --t-width 8 --g-width 8 --reward-scale 0.25
    reject "fit of a policy file" "policy.bin" "" $FI --models "$ok_out/seed0/policy.bin" --dataset "$F/good-pendulum.hdf5" \
      --preset pendulum-medium --t-width 8 --g-width 8
  elif [[ -x "$bin/$T" ]]; then
    fail "$T tiny run (control)" "no $ok_out/seed0/models.bin"
  fi
  # A dataset made by sdv_make_dataset for Pendulum, given to sdv_train for another environment.
  made="$work/runs/made"
  accept "tiny random dataset" $M --kind random --steps 300 --behavior-episodes 1 --out "$made"
  if [[ -f "$made/pendulum-random.hdf5" ]]; then
    o=$(fresh); reject "made pendulum dataset for toy-continuous" "dimensions disagree" "$o" $T --out "$o" \
      --env toy-continuous --preset toy-continuous --dataset "$made/pendulum-random.hdf5"
    if [[ -f "$ok_out/seed0/models.bin" ]]; then
      o=$(fresh); reject "--models fitted to other data" "normaliser differs" "$o" $T --out "$o" \
        --dataset "$made/pendulum-random.hdf5" "${tiny[@]:2}" --models "$ok_out/seed0/models.bin"
      reject "fit of other data" "normaliser differs" "" $FI --models "$ok_out/seed0/fit.bin" \
        --dataset "$made/pendulum-random.hdf5" --t-width 8 --g-width 8
    fi
  elif [[ -x "$bin/$M" ]]; then
    fail "$M tiny random dataset (control)" "no $made/pendulum-random.hdf5"
  fi
fi
ok_csv="$work/runs/ok_sac.csv" ok_pol="$work/runs/ok_sac.bin"
accept "tiny run" $S --steps 300 --start-steps 100 --eval-every 300 --eval-episodes 1 --hidden 8 --batch-size 16 \
  --csv "$ok_csv" --save-policy "$ok_pol"
[[ ! -x "$bin/$S" || (-f $ok_csv && -f $ok_pol) ]] || fail "$S tiny run (control)" "missing $ok_csv or $ok_pol"

summary=""
for p in "${!per_program[@]}"; do summary+=" $p=${per_program[$p]}"; done
echo "bad-input program cases: $cases ($summary ), controls: $controls, failures: $failures, skipped (program absent): $skipped"
[[ $failures -eq 0 ]]
