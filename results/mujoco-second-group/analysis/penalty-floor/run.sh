#!/bin/sh
# The fit of each finished SDV run of the second group on its data and on its final policy's own
# transitions (10 000 steps in the real environment, deterministic actions), on the run directories
# of /work/runs/mujoco-second-group. sdv_fit_info built at commit 71f7bb9 (its --policy is 3c0e534's)
# wrote these files byte for byte. Seconds each. Then: python3 table.py > table.md
set -e
B=${SDV_FIT_INFO:-build/examples/sdv_fit_info}
O=results/mujoco-second-group/analysis/penalty-floor
R=/work/runs/mujoco-second-group/runs
# TASK:DATASET:SEEDS
for job in walker2d-medium-replay:/work/runs/datasets-walker-s1000-seed1:0,1,2 \
           hopper-medium-replay:/work/runs/datasets-hopper-spread-mr:0,1,2; do
  task=${job%%:*}; rest=${job#*:}; data=${rest%%:*}; short=$(echo $task | sed 's/-medium-replay/-mr/')
  for s in $(echo ${rest#*:} | tr , ' '); do
    $B --models $R/$task/sdv/s$s/seed$s/fit.bin --dataset $data/$task.hdf5 \
       --policy $R/$task/sdv/s$s/seed$s/policy.bin --policy-steps 10000 \
       --json $O/$short-sdv-s$s.json > $O/$short-sdv-s$s.txt
  done
done
