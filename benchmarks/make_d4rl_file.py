#!/usr/bin/python3
"""Writes a small D4RL-layout HDF5 file with h5py, laid out the way D4RL's own files are.

Datasets: observations (N x 11, float64), actions (N x 3, float64), rewards (N, float64),
terminals and timeouts (N, numpy bool, which h5py stores as an int8 enum), no
next_observations, infos/{qpos,qvel,action_log_probs} and metadata/{algorithm, env, kind,
behavior_score, seed, policy/...}. Episodes are contiguous and end with a terminal or a timeout;
the last one is cut by the end of the file with a timeout, as in D4RL's files.

Prints one JSON object on stdout describing what a careful loader must make of the file:
  {"path", "rows", "expected_transitions", "expected_terminals", "malformed", "key", "row"}
where `key` (and `row`, for --malformed nan) is what the loader's error message must name.
Transitions expected: every row except timeout steps that are not terminal (their next state was
never recorded) and the file's last row.

Usage: make_d4rl_file.py OUT [--malformed KIND] [--rows N] [--seed S]
KIND: missing-key, wrong-rank, length-mismatch, nan, truncated.
"""
import argparse
import json
import os
import sys

import h5py
import numpy as np

OBS_DIM, ACT_DIM = 11, 3
KINDS = ("missing-key", "wrong-rank", "length-mismatch", "nan", "truncated")


def episode_flags(rows, rng):
    terminals = np.zeros(rows, dtype=bool)
    timeouts = np.zeros(rows, dtype=bool)
    start = 0
    while start < rows:
        length = int(rng.integers(5, 40))
        end = min(start + length, rows) - 1
        if end == rows - 1 or rng.random() < 0.5:
            timeouts[end] = True  # time limit (and the file's end)
        else:
            terminals[end] = True  # the agent fell
        start = end + 1
    return terminals, timeouts


def build(rows, seed):
    rng = np.random.default_rng(seed)
    terminals, timeouts = episode_flags(rows, rng)
    obs = np.zeros((rows, OBS_DIM))
    state = rng.normal(size=OBS_DIM)
    for i in range(rows):
        obs[i] = state
        # Each episode starts afresh; within one the state drifts, so obs[i + 1] is s' of row i.
        state = rng.normal(size=OBS_DIM) if (terminals[i] or timeouts[i]) else state + 0.1 * rng.normal(size=OBS_DIM)
    actions = np.clip(rng.normal(scale=0.6, size=(rows, ACT_DIM)), -1.0, 1.0)
    rewards = 1.0 + obs[:, 5] - 1e-3 * np.square(actions).sum(axis=1)
    return obs, actions, rewards, terminals, timeouts


def write(path, rows, seed, malformed):
    obs, actions, rewards, terminals, timeouts = build(rows, seed)
    info = {"path": path, "rows": rows, "malformed": malformed, "key": None, "row": None}
    keep = [i for i in range(rows - 1) if not (timeouts[i] and not terminals[i])]
    info["expected_transitions"] = len(keep)
    info["expected_terminals"] = int(sum(bool(terminals[i]) for i in keep))
    if malformed == "nan":
        info["row"] = rows // 3
        obs[info["row"], 4] = np.nan
        info["key"] = "observations"
    with h5py.File(path, "w") as f:
        if malformed == "wrong-rank":
            f.create_dataset("observations", data=obs.reshape(-1))
            info["key"] = "observations"
        else:
            f.create_dataset("observations", data=obs)
        if malformed == "missing-key":
            info["key"] = "actions"
        else:
            f.create_dataset("actions", data=actions)
        if malformed == "length-mismatch":
            f.create_dataset("rewards", data=rewards[:-3])
            info["key"] = "rewards"
        else:
            f.create_dataset("rewards", data=rewards)
        f.create_dataset("terminals", data=terminals)
        f.create_dataset("timeouts", data=timeouts)
        f.create_dataset("infos/qpos", data=np.zeros((rows, OBS_DIM + 1)))
        f.create_dataset("infos/qvel", data=np.zeros((rows, OBS_DIM)))
        f.create_dataset("infos/action_log_probs", data=np.zeros(rows))
        f["metadata/algorithm"] = "SAC"
        f["metadata/env"] = "hopper-synthetic-v0"
        f["metadata/kind"] = "synthetic \"medium\""
        f["metadata/behavior_score"] = 1234.5
        f["metadata/seed"] = np.int64(seed)
        f.create_dataset("metadata/policy/fc0/weight", data=np.zeros((4, OBS_DIM)))
    if malformed == "truncated":
        size = os.path.getsize(path)
        with open(path, "r+b") as fh:
            fh.truncate(size // 2)
        info["key"] = None  # the whole file is damaged, not one key
    return info


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("out")
    p.add_argument("--malformed", choices=KINDS)
    p.add_argument("--rows", type=int, default=1000)
    p.add_argument("--seed", type=int, default=0)
    a = p.parse_args()
    if a.rows < 10:
        p.error("--rows must be at least 10")
    print(json.dumps(write(a.out, a.rows, a.seed, a.malformed)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
