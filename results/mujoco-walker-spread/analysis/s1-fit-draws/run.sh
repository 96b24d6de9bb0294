#!/bin/bash
# Phase 2 from one SDV walker2d-medium fit (spread file; D/fit.bin, seed 1's by default), other
# phase-2 seeds, 100 epochs, guard on. Seed 2's fit: D=/work/runs/diag-walker-s2fit run.sh 11 12 ...
export OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 OMP_WAIT_POLICY=passive
D=${D:-/work/runs/diag-walker-s1fit}
for s in "$@"; do
  [ -f $D/s$s/seed$s/report.json ] || [ -f $D/s$s/seed$s/diverged.json ] && continue
  /work/runs/bin-7cebffe-native/sdv_train --env walker2d --dataset /work/runs/datasets-walker-s1000/walker2d-medium.hdf5 \
    --preset walker2d-medium --variant sdv --seeds $s --out $D/s$s --threads 1 --epochs 100 --checkpoint-every 10000 \
    --holdout 0.01 --models $D/fit.bin > $D/s$s.log 2>&1
  echo "seed $s rc $?" >> $D/done.txt
done
