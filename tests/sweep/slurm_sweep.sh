#!/usr/bin/env bash
# The sweep tool on a real Slurm: a single-node cluster on localhost (slurm_localhost.sh), a sweep
# of 4 tiny Pendulum runs submitted as one job array, two of them preempted in the middle, once
# the way the time limit does it (SIGTERM to the batch script, which requeues the task itself) and
# once the way Slurm's own preemption does it (scontrol requeue: every process of the job gets
# SIGTERM); then a fifth run under a real 1-minute time limit (--signal=B:TERM@40), signalled,
# requeued and resumed until done. Checks: 4 report.json; each preempted run resumed from its
# checkpoint and ends bitwise identical to the same run done by `sdv_sweep local`; `collect`
# gives the same table as the local sweep; resubmitting a finished sweep submits nothing.
# Exit 77 (ctest: skipped) with the reason where Slurm cannot be installed or started.
# usage: slurm_sweep.sh BIN_DIR WORK_DIR
set -euo pipefail
bin=$(cd "$1" && pwd)
work=$2
here=$(cd "$(dirname "$0")" && pwd)
tool="$here/../../scripts/sdv_sweep"
py=/usr/bin/python3
t0=$SECONDS
say() { echo "[$((SECONDS - t0))s] $*"; }

bash "$here/slurm_localhost.sh" install || exit $?
. "$here/work_dir.sh"
fresh_work_dir "$work"
trap 'bash "$here/slurm_localhost.sh" stop "$work/slurm"' EXIT
bash "$here/slurm_localhost.sh" start "$work/slurm" || exit $?
export SLURM_CONF="$work/slurm/slurm.conf"
say "slurm is up"

"$bin/sdv_make_dataset" --env pendulum --kind medium-replay --seed 3 --out "$work/data" > "$work/make.log"
# 80 epochs of 1500 SAC steps: about 25 s of phase 2 on one core of the reference machine, so
# that a run is still in the middle of phase 2 when the test gets to preempting it. (With 300
# steps per epoch, phase 2 took 6 s once the oneDNN backend landed, and task 1 could finish while
# task 0 was being preempted; scontrol requeue then requeued a finished task.)
cat > "$work/tiny.sweep" <<EOF
# 4 tiny Pendulum runs (sdv, sdv-n x seeds 0, 1)
name = slurm-test
out = out
tasks = pendulum-medium-replay
variants = sdv sdv-n
seeds = 0 1
dataset pendulum-medium-replay = data/pendulum-medium-replay.hdf5
budget model-steps = 1000
budget epochs = 80
budget steps-per-epoch = 1500
budget rollout-batch = 1000
budget eval-episodes = 1
budget checkpoint-every = 100
override k = 3
override value-width = 64
override t-width = 64
override g-width = 64
override sac-width = 64
override batch-size = 64
threads = 1
slurm-time = 00:10:00
slurm-signal = 60
slurm-max-running = 2
EOF
sweep="$work/tiny.sweep"
out="$work/out"

job=$("$py" "$tool" submit "$sweep" | tail -n 1)
[[ "$job" =~ ^[0-9]+$ ]] || { echo "submit did not print a job id: '$job'"; exit 1; }
say "submitted job array $job"
# Submitting again while the array is queued or running submits nothing.
"$py" "$tool" submit "$sweep" > "$work/submit_again.txt"
grep -q "nothing to submit" "$work/submit_again.txt" || { cat "$work/submit_again.txt"; echo "a queued run was submitted twice"; exit 1; }

epochs_logged() {  # rows of a run's policy.csv (0 if none yet)
  local f="$out/runs/pendulum-medium-replay/$1/seed$2/policy.csv"
  [ -f "$f" ] && echo $(($(wc -l < "$f") - 1)) || echo 0
}
wait_epochs() {  # wait until run $1 (dir $2, seed $3) has logged $4 epochs
  for _ in $(seq 600); do
    [ "$(epochs_logged "$2" "$3")" -ge "$4" ] && return 0
    if [ -z "$(squeue -h -j "$job" 2>/dev/null)" ]; then
      echo "job array $job ended before run $1 logged $4 epochs"; cat "$out"/slurm/*.out; break
    fi
    sleep 0.2
  done
  echo "run $1 never logged $4 epochs"; "$py" "$tool" status "$sweep"; exit 1
}
# Requeued jobs wait 2 minutes before they are eligible again (Slurm's fixed delay after a
# requeue); the test moves their start to now so that it takes seconds, but only once a task has
# been pending for 5 s: started at once, the new instance can reach slurmd before the old one is
# cleaned up, and slurmd kills it ("Job credential revoked"), failing the task. Best effort: a
# task may start (or squeue fail) between the listing and the update, which must not end the
# test under set -e.
declare -A pending_since=()
release_requeued() {
  local id st reason
  while read -r id st reason; do
    if [ "$st" = PENDING ] && [ "$reason" = BeginTime ]; then
      [ -n "${pending_since[$id]:-}" ] || pending_since[$id]=$SECONDS
      if [ $((SECONDS - pending_since[$id])) -ge 5 ] && scontrol update JobId="$id" StartTime=now; then
        echo "released requeued task $id"; unset "pending_since[$id]"
      fi
    fi
  done < <(squeue -h -j "$job" -r -o '%i %T %r' 2>/dev/null || true)
}
# A task that left the queue without its report failed: say so at once, with its Slurm output.
reports() { find "$1" -path '*/seed*/report.json' 2>/dev/null | wc -l; }
check_not_lost() {  # $1 = runs directory, $2 = reports expected there, $3 = Slurm output files
  if [ "$(reports "$1")" -lt "$2" ] && [ -z "$(squeue -h -j "$job" 2>/dev/null)" ]; then
    sleep 2; [ "$(reports "$1")" -ge "$2" ] && return 0
    echo "job $job left the queue with $(reports "$1") of $2 runs finished"; tail -n 30 $3
    grep -h "JobId=$job" "$work/slurm/log/slurmctld.log" | tail -n 20; exit 1
  fi
}

# Preempts task $1 (run directory $2) with the command that follows, once the run has logged 5
# epochs. scancel/scontrol may answer "Job can not be altered now" (and scancel then retries for
# ever) while a task is still being set up: each try is bounded, and repeated until the run's
# log shows the interruption.
preempt() {
  local task=$1 dir=$2; shift 2
  wait_epochs "$task" "$dir" "${dir##*/s}" 5
  local log="$out/runs/pendulum-medium-replay/$dir/run.log"
  local report="$out/runs/pendulum-medium-replay/$dir/seed${dir##*/s}/report.json"
  for _ in $(seq 20); do
    [ ! -f "$report" ] || { echo "task $task: finished before it could be preempted (runs too short)"; exit 1; }
    timeout 5 "$@" || true
    for _ in $(seq 10); do grep -q "interrupted: checkpoint" "$log" && return 0; sleep 0.5; done
  done
  echo "task $task: not interrupted by: $*"; cat "$log"; exit 1
}
# Run 0 (sdv, seed 0): SIGTERM to the batch script only, as --signal=B:TERM@60 does before the
# time limit. The task passes it on, sdv_train saves its checkpoint and exits with 130, and the
# task requeues itself.
preempt 0 sdv/s0 scancel --batch --signal=TERM "${job}_0"
say "preempted ${job}_0 at epoch $(epochs_logged sdv/s0 0) (SIGTERM to the batch script)"
# Run 1 (sdv, seed 1): requeued by Slurm, as a preemption with PreemptMode=REQUEUE does.
preempt 1 sdv/s1 scontrol requeue "${job}_1"
say "preempted ${job}_1 at epoch $(epochs_logged sdv/s1 1) (scontrol requeue)"

deadline=$((SECONDS + 400))
while :; do
  release_requeued
  n=$(reports "$out/runs")
  [ "$n" -eq 4 ] && [ -z "$(squeue -h -j "$job" 2>/dev/null)" ] && break
  check_not_lost "$out/runs" 4 "$out/slurm/*.out"
  if [ $SECONDS -gt $deadline ]; then
    echo "timed out: $n of 4 runs finished"; squeue; "$py" "$tool" status "$sweep"
    tail -n 20 "$out"/slurm/*.out; exit 1
  fi
  sleep 1
done
say "all 4 array tasks finished"
"$py" "$tool" status "$sweep" | tee "$work/status.txt"
grep -q "^4 done, 0 running, 0 waiting, 0 failed" "$work/status.txt"

# The preempted runs really were interrupted and resumed (not restarted from scratch).
for r in sdv/s0 sdv/s1; do
  log="$out/runs/pendulum-medium-replay/$r/run.log"
  grep -q "interrupted: checkpoint" "$log" || { echo "$r: no interruption in its run.log"; cat "$log"; exit 1; }
  grep -q "resumed from" "$log" || { echo "$r: not resumed from its checkpoint"; cat "$log"; exit 1; }
  grep -q "restart 1" "$log" || { echo "$r: no Slurm restart in its run.log"; cat "$log"; exit 1; }
done
grep -q "scontrol requeue .*: done" "$out"/slurm/"${job}"_0.out ||
  { echo "task 0 did not requeue itself"; cat "$out"/slurm/"${job}"_0.out; exit 1; }

# Resubmitting a finished sweep is safe: nothing to submit.
"$py" "$tool" submit "$sweep" | tee "$work/resubmit.txt"
grep -q "nothing to submit" "$work/resubmit.txt"

"$py" "$tool" collect "$sweep" > "$work/collect.txt"

# The time limit itself: one long run (200 epochs, about 90 s of work) under a 1-minute limit with
# --signal=B:TERM@40.
# slurmctld checks limits every 30 s, so the SIGTERM comes 20-50 s into each attempt; the task
# checkpoints, requeues itself and resumes until the run is done.
sed -e 's/^name = .*/name = slurm-time-limit/' -e 's/^out = out/out = out-time-limit/' \
    -e 's/^variants = .*/variants = sdv/' -e 's/^seeds = .*/seeds = 0/' -e 's/^budget epochs = .*/budget epochs = 200/' \
    -e 's/^slurm-time = .*/slurm-time = 1/' -e 's/^slurm-signal = .*/slurm-signal = 40/' "$sweep" > "$work/time-limit.sweep"
job=$("$py" "$tool" submit "$work/time-limit.sweep" | tail -n 1)
say "submitted the time-limit run as job $job"
# Meanwhile, on the other CPU: the same 4-run sweep on this machine, uninterrupted (the reference).
"$py" "$tool" local "$sweep" --out "$work/ref" -j 1 > "$work/ref.log" &
ref_pid=$!
deadline=$((SECONDS + 400))
tl="$work/out-time-limit/runs/pendulum-medium-replay/sdv/s0"
until [ -f "$tl/seed0/report.json" ] && [ -z "$(squeue -h -j "$job" 2>/dev/null)" ]; do
  release_requeued
  check_not_lost "$tl" 1 "$work/out-time-limit/slurm/*.out"
  [ $SECONDS -lt $deadline ] || { echo "time-limit run: timed out"; squeue; tail -n 30 "$tl/run.log"; exit 1; }
  sleep 1
done
n=$(grep -c "interrupted: checkpoint" "$tl/run.log" || true)
grep -q "resumed from" "$tl/run.log" && [ "$n" -ge 1 ] ||
  { echo "time-limit run: not interrupted and resumed"; cat "$tl/run.log"; exit 1; }
[ "$(grep -c "scontrol requeue .*: done" "$work/out-time-limit/slurm/${job}_0.out")" -eq "$n" ] ||
  { echo "time-limit run: not requeued after each interruption"; cat "$work/out-time-limit/slurm/${job}_0.out"; exit 1; }
say "time-limit run: SIGTERM before the limit $n time(s), requeued and resumed each time, finished"
wait "$ref_pid" || { cat "$work/ref.log"; exit 1; }
"$py" "$tool" collect "$sweep" --out "$work/ref" > /dev/null
for r in sdv/s0 sdv/s1 sdv-n/s0 sdv-n/s1; do
  s=${r##*/s}
  a="$out/runs/pendulum-medium-replay/$r/seed$s"
  b="$work/ref/runs/pendulum-medium-replay/$r/seed$s"
  for f in policy.bin models.bin policy.csv models.csv config.json; do
    [ "$f" = models.bin ] && [ ! -f "$b/$f" ] && continue
    cmp "$a/$f" "$b/$f" || { echo "$r: $f differs from the local run"; exit 1; }
  done
  sa=$(grep -o '"eval_scores": \[[^]]*\]' "$a/report.json")
  sb=$(grep -o '"eval_scores": \[[^]]*\]' "$b/report.json")
  [ "$sa" = "$sb" ] || { echo "$r: eval scores differ: $sa vs $sb"; exit 1; }
done
echo "slurm runs (2 preempted and resumed) bitwise identical to the local runs"
cmp "$out/results.csv" "$work/ref/results.csv"
# The same table but for the runs' wall times (the diagnostics' last column), which no rerun repeats.
hours_out() { sed -E 's/\| [0-9]+\.[0-9] \+ [0-9]+\.[0-9] \|$/| (hours) |/' "$1"; }
cmp <(hours_out "$out/results.md") <(hours_out "$work/ref/results.md")
# The score table's rows (the diagnostics table below it has a row per run).
rows=$(awk '/^\| task \| variant \| settings \| seeds \| score /{t=1; next} t && /^$/{t=0} t && /^\| pendulum-medium-replay \| /{n++} END{print n+0}' "$out/results.md")
[ "$rows" -eq 2 ] || { echo "expected 2 table rows, got $rows"; cat "$out/results.md"; exit 1; }
grep -q '^| pendulum-medium-replay | SDV | – | 2 | ' "$out/results.md"
grep -q '^| pendulum-medium-replay | SDV-n | – | 2 | ' "$out/results.md"
cat "$out/results.md"
say "slurm sweep: passed"
