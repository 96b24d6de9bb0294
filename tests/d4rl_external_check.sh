#!/usr/bin/env bash
# Checks sdv's D4RL loader against files written by h5py (as D4RL's are), not by sdv itself:
# the good file must load with the expected number of transitions and terminals, and each
# malformed one must make sdv_dataset_info exit 2 with a message naming the file and the key.
# Usage: d4rl_external_check.sh SDV_DATASET_INFO PYTHON3 MAKE_D4RL_FILE_PY WORK_DIR
set -euo pipefail

if [[ $# -ne 4 ]]; then
  echo "usage: $0 SDV_DATASET_INFO PYTHON3 MAKE_D4RL_FILE_PY WORK_DIR" >&2
  exit 2
fi
info_bin=$1 py=$2 maker=$3 work=$4
rm -rf "$work"
mkdir -p "$work"
failures=0
fail() { echo "FAIL: $*" >&2; failures=$((failures + 1)); }

# Reads field $2 of the JSON object in $1 with Python (no jq on the CI machine).
json_field() { "$py" -c 'import json, sys; v = json.loads(sys.argv[1])[sys.argv[2]]; print("" if v is None else v)' "$1" "$2"; }

# The good file.
good="$work/good.hdf5"
meta=$("$py" "$maker" "$good")
want=$(json_field "$meta" expected_transitions)
want_term=$(json_field "$meta" expected_terminals)
set +e
out=$("$info_bin" "$good" --json 2>"$work/good.err")
rc=$?
set -e
if [[ $rc -ne 0 ]]; then
  fail "good file: exit $rc: $(cat "$work/good.err")"
else
  got=$(json_field "$out" transitions)
  got_term=$(json_field "$out" terminals)
  [[ "$got" == "$want" ]] || fail "good file: $got transitions, expected $want"
  [[ "$got_term" == "$want_term" ]] || fail "good file: $got_term terminals, expected $want_term"
  [[ "$(json_field "$out" obs_dim)" == 11 ]] || fail "good file: obs_dim $(json_field "$out" obs_dim), expected 11"
  [[ "$(json_field "$out" act_dim)" == 3 ]] || fail "good file: act_dim $(json_field "$out" act_dim), expected 3"
  [[ "$(json_field "$out" valid)" == True ]] || fail "good file: not valid: $(json_field "$out" validation_error)"
  env=$("$py" -c 'import json, sys; print(json.loads(sys.argv[1])["metadata"]["env"])' "$out")
  kind=$("$py" -c 'import json, sys; print(json.loads(sys.argv[1])["metadata"]["kind"])' "$out")
  [[ "$env" == hopper-synthetic-v0 ]] || fail "good file: metadata env '$env'"
  [[ "$kind" == 'synthetic "medium"' ]] || fail "good file: metadata kind '$kind'"
  echo "good file: $got transitions, $got_term terminals (expected $want, $want_term)"
fi
# The text output works too.
"$info_bin" "$good" >/dev/null || fail "good file: text output failed"

# The malformed files.
for kind in missing-key wrong-rank length-mismatch nan truncated; do
  f="$work/$kind.hdf5"
  meta=$("$py" "$maker" "$f" --malformed "$kind")
  key=$(json_field "$meta" key)
  row=$(json_field "$meta" row)
  set +e
  "$info_bin" "$f" --json >"$work/$kind.out" 2>"$work/$kind.err"
  rc=$?
  set -e
  msg=$(cat "$work/$kind.err")
  if [[ $rc -ne 2 ]]; then fail "$kind: exit $rc, expected 2 ($msg)"; continue; fi
  [[ "$msg" == *"$f"* ]] || fail "$kind: message does not name the file: $msg"
  if [[ -n "$key" ]]; then
    [[ "$msg" == *"'$key'"* ]] || fail "$kind: message does not name key '$key': $msg"
  else
    [[ "$msg" == *truncated* ]] || fail "$kind: message does not say truncated: $msg"
  fi
  if [[ -n "$row" ]]; then
    [[ "$msg" == *"row $row,"* ]] || fail "$kind: message does not name row $row: $msg"
  fi
  [[ ! -s "$work/$kind.out" ]] || fail "$kind: printed a report on stdout"
  echo "$kind: exit 2: $msg"
done

# Command-line errors.
set +e
"$info_bin" "$good" --bogus >/dev/null 2>&1; [[ $? -eq 2 ]] || fail "unknown flag: exit code not 2"
"$info_bin" >/dev/null 2>&1; [[ $? -eq 2 ]] || fail "no file: exit code not 2"
"$info_bin" "$work/absent.hdf5" >/dev/null 2>&1; [[ $? -eq 2 ]] || fail "absent file: exit code not 2"
"$info_bin" --help >/dev/null 2>&1; [[ $? -eq 0 ]] || fail "--help: exit code not 0"
set -e

if [[ $failures -ne 0 ]]; then
  echo "$failures check(s) failed" >&2
  exit 1
fi
echo "all D4RL external checks passed"
