#!/bin/bash
# Throughput of one 2-thread process against two 1-thread processes side by side (the training jobs paused).
B=/work/main/build/benchmarks/sdv_bench
P1=$(pgrep -f 'bin/sdv_train --resume'); P2=$(pgrep -f sdv_make_dataset)
kill -STOP $P1 $P2
trap 'kill -CONT $P1 $P2' EXIT
run() { OMP_WAIT_POLICY=passive $B --benchmark_filter="^$1/threads:$2/compute:1/real_time\$" --benchmark_min_time=$3 --benchmark_format=csv 2>/dev/null | grep '^"' | cut -d, -f1,3; }
for r in 1 2 3; do
  for bm in BM_SacUpdate BM_SdvModelStep; do
    echo "round $r $bm 1T-alone $(run $bm 1 2)"
    echo "round $r $bm 2T-alone $(run $bm 2 2)"
    run $bm 1 2 > /tmp/j_a & run $bm 1 2 > /tmp/j_b; wait
    echo "round $r $bm 1T-pair $(cat /tmp/j_a) | $(cat /tmp/j_b)"
  done
done
