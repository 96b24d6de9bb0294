#!/bin/bash
# scratch: fall_causes over a run's checkpoint policies, one markdown row each.
#   fall_causes_table.sh FALL_CAUSES ENV DATASET EPISODES SEED POLICY_CSV pEPOCH.bin...
# (the policies as checkpoint_policy writes them, named by their epoch; POLICY_CSV the run's log,
# for the evaluation logged at that epoch)
set -euo pipefail
tool=$1 env=$2 data=$3 episodes=$4 seed=$5 log=$6
shift 6
echo "| epoch | logged score (10 episodes) | score ($episodes fresh episodes) | fell within 30 steps | fell later | lowest pitch in the first 40 steps (median) |"
echo "|---|---|---|---|---|---|"
for p in "$@"; do
  e=$(basename "$p" .bin); e=${e#p}
  out=$("$tool" "$env" "$p" "$data" "$episodes" "$seed")
  logged=$(awk -F, -v e="$e" '$1 == e { printf "%.1f", $5 }' "$log")
  score=$(sed -n 's/.*mean score \([-0-9.]*\)$/\1/p' <<< "$out" | head -1)
  share() { sed -n "/$1/s/.*( *\([0-9.]*\)%).*/\1/p" <<< "$out"; }  # the episodes' share on the bucket's line
  early=$(share 'fell, length < 30')
  later=$( (share 'fell, [0-9]*-[0-9]*'; echo 0) | awk '{ s += $1 } END { printf "%.1f", s }')
  pitch=$(sed -n "s/^all the policy's episodes:.*quantiles 1\/10\/50\/90% [-+0-9.]* [-+0-9.]* \([-+0-9.]*\).*/\1/p" <<< "$out")
  echo "| $e | $logged | $score | ${early:-0.0}% | $later% | $pitch |"
done
