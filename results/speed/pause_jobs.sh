# Sourced by the speed scripts here, so that a benchmark sees quiet cores: pause_jobs stops
# (SIGSTOP) any sdv_train or sdv_make_dataset running on the machine, continue_jobs continues
# them. Call continue_jobs from the caller's EXIT trap, set before pause_jobs.
PAUSED_JOBS=""
pause_jobs() {
  PAUSED_JOBS=$(pgrep -f -d ' ' '(^|/)sdv_(train|make_dataset)( |$)' || true)
  if [ -n "$PAUSED_JOBS" ]; then echo "pausing $PAUSED_JOBS" >&2; kill -STOP $PAUSED_JOBS; fi
}
continue_jobs() {
  if [ -n "$PAUSED_JOBS" ]; then kill -CONT $PAUSED_JOBS; fi
}
