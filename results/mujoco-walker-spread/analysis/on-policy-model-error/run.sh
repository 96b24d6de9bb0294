#!/bin/bash
# The fit on the policies' own transitions (a diagnosis, off the protocol). Phase 2 from SDV seed 1's
# fit on the walker spread file (../s1-fit-draws/fit.bin) with phase-2 seed S for E epochs, then
# sdv_fit_info --policy on the policy it ends with. Usage: run.sh OUT S:E [S:E ...]
#   BIN: 7cebffe's programs (the sweep's sdv_train); FI: an sdv_fit_info with --policy (3c0e534 or later)
set -e
export OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 OMP_WAIT_POLICY=passive
HERE=$(cd "$(dirname "$0")" && pwd)
BIN=${BIN:-/work/runs/bin-7cebffe-native}
FI=${FI:-build/examples/sdv_fit_info}
DATA=${DATA:-/work/runs/datasets-walker-s1000/walker2d-medium.hdf5}
FIT=$HERE/../s1-fit-draws/fit.bin
OUT=$1; shift
for se in "$@"; do
  s=${se%:*}; e=${se#*:}
  [ -f "$OUT/s$s-e$e/seed$s/policy.bin" ] || "$BIN/sdv_train" --env walker2d --dataset "$DATA" --preset walker2d-medium \
    --variant sdv --seeds "$s" --out "$OUT/s$s-e$e" --threads 1 --epochs "$e" --checkpoint-every 100000 --holdout 0.01 \
    --models "$FIT" > "$OUT/s$s-e$e.log" 2>&1
  "$FI" --models "$FIT" --dataset "$DATA" --policy "$OUT/s$s-e$e/seed$s/policy.bin" --policy-steps 5000 \
    --json "$HERE/s$s-e$e.json" > "$HERE/s$s-e$e.txt"
done
