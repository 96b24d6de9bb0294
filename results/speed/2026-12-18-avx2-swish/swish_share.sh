#!/bin/bash
# The 3 x 256 Swish MLP train step (batch 256) against the same backend's 256^3 product, oneDNN
# f32, 1 thread: ROUNDS alternating rounds of BM_GemmPeak, BM_MlpSwishTrainStep and its forward
# and backward parts. Any sdv_train or sdv_make_dataset running is paused for the window.
# Usage: bash swish_share.sh [path/to/sdv_bench] [ROUNDS]   (defaults: build/benchmarks/sdv_bench, 5)
set -u
B=${1:-build/benchmarks/sdv_bench}
ROUNDS=${2:-5}
if [ ! -x "$B" ]; then echo "swish_share.sh: no executable sdv_bench at '$B'" >&2; exit 2; fi
source "$(dirname "$0")/../pause_jobs.sh"
trap continue_jobs EXIT
pause_jobs
run() {
  OMP_WAIT_POLICY=passive "$B" --benchmark_filter="^$1/threads:1/compute:1(/real_time)?\$" --benchmark_min_time=$2 \
    --benchmark_format=csv 2>/dev/null | grep '^"' | cut -d, -f1,3,5,11-
}
for r in $(seq 1 "$ROUNDS"); do
  for bm in BM_GemmPeak BM_MlpSwishTrainStep BM_MlpSwishForward BM_MlpSwishBackward BM_MlpSwishAdam; do
    echo "round $r $(run $bm 1)"
  done
done
