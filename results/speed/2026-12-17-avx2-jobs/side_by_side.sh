#!/bin/bash
# Throughput of one 2-thread process against two 1-thread processes side by side.
# Usage: bash side_by_side.sh [path/to/sdv_bench]   (default: build/benchmarks/sdv_bench)
# Any sdv_train or sdv_make_dataset running on the machine is paused (SIGSTOP) for the window
# and continued on exit, so the benchmark sees a quiet machine.
set -u
B=${1:-build/benchmarks/sdv_bench}
if [ ! -x "$B" ]; then echo "side_by_side.sh: no executable sdv_bench at '$B'" >&2; exit 2; fi
source "$(dirname "$0")/../pause_jobs.sh"
TMP=$(mktemp -d)
trap 'continue_jobs; rm -rf "$TMP"' EXIT
pause_jobs
run() { OMP_WAIT_POLICY=passive "$B" --benchmark_filter="^$1/threads:$2/compute:1/real_time\$" --benchmark_min_time=$3 --benchmark_format=csv 2>/dev/null | grep '^"' | cut -d, -f1,3; }
for r in 1 2 3; do
  for bm in BM_SacUpdate BM_SdvModelStep; do
    echo "round $r $bm 1T-alone $(run $bm 1 2)"
    echo "round $r $bm 2T-alone $(run $bm 2 2)"
    run $bm 1 2 > "$TMP/a" & run $bm 1 2 > "$TMP/b"; wait
    echo "round $r $bm 1T-pair $(cat "$TMP/a") | $(cat "$TMP/b")"
  done
done
