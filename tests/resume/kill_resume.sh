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
kill -INT "$pid"
rc=0
wait "$pid" || rc=$?
[ "$rc" -eq 130 ] || { echo "SIGINT: expected exit code 130, got $rc"; cat "$work/int.log"; exit 1; }
[ -f "$work/int/seed0/checkpoint.bin" ] || { echo "SIGINT: no checkpoint written"; exit 1; }
grep -q "interrupted: checkpoint" "$work/int.log"
"$bin/sdv_train" --resume "$work/int" >> "$work/int.log"
cmp "$work/ref/seed0/policy.bin" "$work/int/seed0/policy.bin"
echo "SIGINT: checkpoint saved, exit 130, resumed run bitwise identical"
