#!/usr/bin/env bash
# Every program, run twice with the same seed and thread count, gives bitwise identical results.
# usage: determinism.sh BIN_DIR WORK_DIR
set -euo pipefail
bin=$1
work=$2
rm -rf "$work"
mkdir -p "$work"
pass=0
same() {  # same LABEL FILE_A FILE_B
  cmp "$2" "$3" || { echo "FAIL: $1 differs ($2 vs $3)"; exit 1; }
  pass=$((pass + 1))
  echo "ok: $1"
}

for r in 1 2; do
  "$bin/sdv_make_dataset" --kind random,medium-replay --steps 2000 --seed 4 --out "$work/ds$r" > /dev/null
done
same "sdv_make_dataset random" "$work/ds1/pendulum-random.hdf5" "$work/ds2/pendulum-random.hdf5"
same "sdv_make_dataset medium-replay" "$work/ds1/pendulum-medium-replay.hdf5" "$work/ds2/pendulum-medium-replay.hdf5"
ds="$work/ds1/pendulum-medium-replay.hdf5"

for r in 1 2; do "$bin/sdv_dataset_info" "$ds" --json > "$work/info$r.json"; done
same "sdv_dataset_info" "$work/info1.json" "$work/info2.json"

for r in 1 2; do
  "$bin/sdv_online_sac" --steps 1500 --eval-every 500 --eval-episodes 2 --seed 5 --csv "$work/sac$r.csv" \
      --save-policy "$work/sac$r.bin" > /dev/null
  cut -d, -f1-11 "$work/sac$r.csv" > "$work/sac$r.cols"  # the last column is wall time
done
same "sdv_online_sac policy" "$work/sac1.bin" "$work/sac2.bin"
same "sdv_online_sac log" "$work/sac1.cols" "$work/sac2.cols"

flags=(--dataset "$ds" --preset pendulum-medium-replay --model-steps 300 --epochs 2 --steps-per-epoch 200
       --rollout-batch 1000 --value-width 64 --t-width 64 --g-width 64 --sac-width 64 --batch-size 64
       --eval-episodes 2 --seeds 0,1)
for threads in 1 2; do
  for r in 1 2; do "$bin/sdv_train" "${flags[@]}" --threads "$threads" --out "$work/train$threads-$r" > /dev/null; done
  for s in 0 1; do
    same "sdv_train policy (seed $s, $threads threads)" "$work/train$threads-1/seed$s/policy.bin" "$work/train$threads-2/seed$s/policy.bin"
    same "sdv_train models (seed $s, $threads threads)" "$work/train$threads-1/seed$s/models.bin" "$work/train$threads-2/seed$s/models.bin"
  done
done

for r in 1 2; do
  "$bin/sdv_quickstart" --seeds 1 --jobs 2 --model-steps 200 --epochs 1 --out "$work/qs$r" > /dev/null
  grep -v wall_seconds "$work/qs$r/report.json" > "$work/qs$r.report"
done
same "sdv_quickstart curves" "$work/qs1/curves.csv" "$work/qs2/curves.csv"
same "sdv_quickstart report" "$work/qs1.report" "$work/qs2.report"

if [ -x "$bin/sdv_toy" ]; then
  # A shortened budget: determinism needs the same computation twice, not a converged result.
  for r in 1 2; do
    "$bin/sdv_toy" --seed 1 --model-steps 500 --epochs 2 --steps-per-epoch 500 > "$work/toy$r.txt" 2>&1 || true
  done
  # Wall times such as "(8.0s)" are the only thing allowed to differ.
  sed -E 's/[0-9]+(\.[0-9]+)?s\b/<t>/g' "$work/toy1.txt" > "$work/toy1.f"
  sed -E 's/[0-9]+(\.[0-9]+)?s\b/<t>/g' "$work/toy2.txt" > "$work/toy2.f"
  same "sdv_toy output" "$work/toy1.f" "$work/toy2.f"
fi
echo "$pass passed, 0 failed"
