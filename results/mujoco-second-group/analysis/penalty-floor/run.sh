#!/bin/sh
# The fit of each finished SDV run of the second group on its data and on its final policy's own
# transitions (10 000 steps in the real environment, deterministic actions): sdv_fit_info of commit
# 77c2815 (the --policy of 3c0e534), on the run directories of /work/runs/mujoco-second-group.
# Seconds each. Then: python3 table.py > table.md
set -e
B=${SDV_FIT_INFO:-build/examples/sdv_fit_info}
O=results/mujoco-second-group/analysis/penalty-floor
R=/work/runs/mujoco-second-group/runs
for s in 0 1 2; do
  $B --models $R/walker2d-medium-replay/sdv/s$s/seed$s/fit.bin \
     --dataset /work/runs/datasets-walker-s1000-seed1/walker2d-medium-replay.hdf5 \
     --policy $R/walker2d-medium-replay/sdv/s$s/seed$s/policy.bin --policy-steps 10000 \
     --json $O/walker2d-mr-sdv-s$s.json > $O/walker2d-mr-sdv-s$s.txt
done
for s in 0 1 2; do
  $B --models $R/hopper-medium-replay/sdv/s$s/seed$s/fit.bin \
     --dataset /work/runs/datasets-hopper-spread-mr/hopper-medium-replay.hdf5 \
     --policy $R/hopper-medium-replay/sdv/s$s/seed$s/policy.bin --policy-steps 10000 \
     --json $O/hopper-mr-sdv-s$s.json > $O/hopper-mr-sdv-s$s.txt
done
