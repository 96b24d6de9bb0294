#!/usr/bin/env bash
# Kill-and-resume test: a run killed with SIGKILL at random points and resumed with --resume
# must end with a policy.bin and scores bitwise identical to an uninterrupted run.
# usage: kill_resume.sh BIN_DIR WORK_DIR
set -euo pipefail
bin=$1
work=$2
rm -rf "$work"
mkdir -p "$work"
data="$work/data"
"$bin/sdv_make_dataset" --env pendulum --kind medium-replay --seed 3 --out "$data" > "$work/make.log"
ds="$data/pendulum-medium-replay.hdf5"
flags=(--dataset "$ds" --preset pendulum-medium-replay --seeds 0 --model-steps 3000 --epochs 6
       --steps-per-epoch 400 --rollout-batch 2000 --k 3 --value-width 64 --t-width 64 --g-width 64
       --sac-width 64 --batch-size 64 --eval-episodes 2 --checkpoint-every 250)

start=$(date +%s.%N)
"$bin/sdv_train" "${flags[@]}" --out "$work/ref" > "$work/ref.log"
total=$(echo "$(date +%s.%N) - $start" | bc)
echo "uninterrupted run: ${total}s"

# Kill the second run at random moments until it has finished.
"$bin/sdv_train" "${flags[@]}" --out "$work/cut" > "$work/cut.log" &
pid=$!
kills=0
# The first kill lands somewhere in phase 1 or early phase 2, the second in what remains.
for attempt in 1 2; do
  delay=$(awk -v t="$total" -v s="$RANDOM" 'BEGIN { srand(s); printf "%.2f", 0.2 * t + rand() * 0.3 * t }')
  sleep "$delay"
  if kill -0 "$pid" 2>/dev/null; then
    kill -9 "$pid"
    wait "$pid" 2>/dev/null || true
    kills=$((kills + 1))
    echo "killed after ${delay}s"
    "$bin/sdv_train" --resume "$work/cut" >> "$work/cut.log" &
    pid=$!
  fi
done
wait "$pid"
echo "kills: $kills"
grep "resumed from" "$work/cut.log" || true
[ "$kills" -ge 1 ] || { echo "the run finished before it could be killed"; exit 1; }

cmp "$work/ref/seed0/policy.bin" "$work/cut/seed0/policy.bin"
ref_scores=$(grep -o '"eval_scores": \[[^]]*\]' "$work/ref/seed0/report.json")
cut_scores=$(grep -o '"eval_scores": \[[^]]*\]' "$work/cut/seed0/report.json")
echo "uninterrupted: $ref_scores"
echo "resumed:       $cut_scores"
[ "$ref_scores" = "$cut_scores" ] || { echo "scores differ"; exit 1; }
grep -q '"final_score"' "$work/cut/seed0/report.json"
echo "kill-and-resume: bitwise identical policy and scores"

# SIGINT: the run saves a checkpoint and exits with 130; resuming it also ends identically.
"$bin/sdv_train" "${flags[@]}" --out "$work/int" > "$work/int.log" &
pid=$!
sleep "$(awk -v t="$total" 'BEGIN { printf "%.2f", 0.4 * t }')"
# No handler may run inside oneDNN's generated GEMM code (it corrupts the heap; see
# include/sdv/io/deferred_signals.hpp): sdv_train catches neither signal, and every thread it
# runs (OpenMP's, the progress ticker) holds both back, to be taken by training's stop test.
stop_bits=$(( (1 << (2 - 1)) | (1 << (15 - 1)) ))  # SIGINT 2, SIGTERM 15
caught=$(awk '/^SigCgt:/ { print $2 }' "/proc/$pid/status")
(( (16#$caught & stop_bits) == 0 )) || { echo "sdv_train installs a handler for SIGINT or SIGTERM (SigCgt $caught)"; exit 1; }
threads=0
for t in /proc/"$pid"/task/*/status; do
  blk=$(awk '/^SigBlk:/ { print $2 }' "$t")
  (( (16#$blk & stop_bits) == stop_bits )) || { echo "a thread of sdv_train does not block SIGINT and SIGTERM ($t: SigBlk $blk)"; exit 1; }
  threads=$((threads + 1))
done
echo "SIGINT and SIGTERM: not caught, blocked in all $threads threads"
kill -INT "$pid"
rc=0
wait "$pid" || rc=$?
[ "$rc" -eq 130 ] || { echo "SIGINT: expected exit code 130, got $rc"; cat "$work/int.log"; exit 1; }
[ -f "$work/int/seed0/checkpoint.bin" ] || { echo "SIGINT: no checkpoint written"; exit 1; }
grep -q "interrupted: checkpoint" "$work/int.log"
"$bin/sdv_train" --resume "$work/int" >> "$work/int.log"
cmp "$work/ref/seed0/policy.bin" "$work/int/seed0/policy.bin"
echo "SIGINT: checkpoint saved, exit 130, resumed run bitwise identical"

# A phase-1 fit without a checkpoint (what sdv_sweep restores from a results folder when a run's
# machine was lost): the run starts phase 2 at once and ends bitwise identical; its report keeps
# phase 1's value diagnostics. A fit that does not fit (here: corrupt) is set aside, phase 1
# runs again, and the result is still identical.
[ -f "$work/ref/seed0/fit.bin" ] || { echo "no fit.bin written after phase 1"; exit 1; }
for case in fit badfit; do
  mkdir -p "$work/$case/seed0"
  awk -v from="$work/ref" -v to="$work/$case" '{ print ($0 == from ? to : $0) }' "$work/ref/args.txt" > "$work/$case/args.txt"
  cp "$work/ref/seed0/fit.bin" "$work/ref/seed0/models.csv" "$work/$case/seed0/"
done
printf 'x' | dd of="$work/badfit/seed0/fit.bin" bs=1 seek=40 conv=notrunc 2> /dev/null
"$bin/sdv_train" --resume "$work/fit" > "$work/fit.log"
grep -q "starts phase 2 from the phase-1 fit" "$work/fit.log" || { echo "fit: not used"; cat "$work/fit.log"; exit 1; }
if grep -q " models .*eta" "$work/fit.log"; then echo "fit: phase 1 ran again"; exit 1; fi
cmp "$work/ref/seed0/policy.bin" "$work/fit/seed0/policy.bin"
diag() { grep -o '"phase1_diagnostics": {[^}]*}' "$1" | tr -d ' \n'; grep -o '"phase1_steps": [0-9]*' "$1"; }
[ "$(diag "$work/ref/seed0/report.json")" = "$(diag "$work/fit/seed0/report.json")" ] ||
  { echo "fit: phase-1 diagnostics differ"; diag "$work/ref/seed0/report.json"; diag "$work/fit/seed0/report.json"; exit 1; }
cmp "$work/ref/seed0/models.csv" "$work/fit/seed0/models.csv"
"$bin/sdv_train" --resume "$work/badfit" > "$work/badfit.log"
grep -q "cannot be used" "$work/badfit.log" || { echo "badfit: no warning"; cat "$work/badfit.log"; exit 1; }
[ -f "$work/badfit/seed0/fit.bin.unusable" ] || { echo "badfit: not set aside"; exit 1; }
cmp "$work/ref/seed0/policy.bin" "$work/badfit/seed0/policy.bin"
echo "phase-1 fit: phase 2 from it bitwise identical; an unusable fit is set aside and phase 1 redone"

# --models takes a fit.bin as it takes a models.bin.
"$bin/sdv_train" "${flags[@]}" --models "$work/ref/seed0/fit.bin" --out "$work/frommodels" > "$work/frommodels.log"
cmp "$work/ref/seed0/policy.bin" "$work/frommodels/seed0/policy.bin"
[ ! -f "$work/frommodels/seed0/fit.bin" ] || { echo "--models run wrote a fit"; exit 1; }
echo "--models FIT: bitwise identical phase 2"
