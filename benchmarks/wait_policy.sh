#!/usr/bin/env bash
# OpenMP's wait policy and sdv's 2-thread hot paths (the README's Threading note): per round,
# sdv_bench (oneDNN f32, 2 threads) once with libgomp's default waiting and once with
# OMP_WAIT_POLICY=passive, in alternation; then each policy's medians and the paired median of
# passive / default per benchmark. Run it on an idle machine for the cost of passive waiting, and
# beside other work (e.g. a 2-thread sdv_train) for what spinning costs there.
#
#   bash benchmarks/wait_policy.sh [BUILD_DIR] [ROUNDS]
set -uo pipefail
cd "$(dirname "$0")/.."
build=${1:-build} rounds=${2:-8}
filter='BM_(MlpSwishTrainStep|SacUpdate|SdvModelStep|Rollout)/threads:2/compute:1/'
out=$(mktemp)
trap 'rm -f "$out"' EXIT
for r in $(seq 1 "$rounds"); do
  echo "round $r/$rounds" >&2
  for policy in default passive; do
    if [ "$policy" = passive ]; then export OMP_WAIT_POLICY=passive; else unset OMP_WAIT_POLICY; fi
    unset GOMP_SPINCOUNT
    "$build/benchmarks/sdv_bench" --benchmark_filter="$filter" --benchmark_min_time=0.5 2>/dev/null |
      awk -v p="$policy" '/^BM_/ { split($1, n, "/"); print p, n[1], $2 }' >> "$out"
  done
done
unset OMP_WAIT_POLICY
/usr/bin/python3 - "$out" <<'PY'
import collections, statistics, sys
t = collections.defaultdict(list)
for line in open(sys.argv[1]):
    policy, bench, ms = line.split()
    t[(bench, policy)].append(float(ms))
print("| benchmark (2 threads, ms) | default | passive | passive / default (paired median) |")
print("|---|---|---|---|")
for bench in sorted({b for b, _ in t}):
    d, p = t[(bench, "default")], t[(bench, "passive")]
    ratio = statistics.median(y / x for x, y in zip(d, p))
    print(f"| {bench} | {statistics.median(d):.2f} | {statistics.median(p):.2f} | {ratio:.3f} |")
PY
