#!/usr/bin/env python3
"""Each finished SDV run's final policy (seedK/policy.bin) on 100 fresh hopper episodes: its score,
how often it falls (terminates before the time limit) and what full-length and fallen episodes
score. The hopper runs' policy.csv comes from a program older than its eval_mean_length and
eval_terminated columns, so this measures after the fact what those columns log from then on.

    PYTHONPATH=build/python python3 results/mujoco-avx2/analysis/src/final_policy_falls.py RUNS_DIR
(RUNS_DIR: the sweep's run directories, e.g. /work/runs/mujoco-avx2/runs/hopper-medium/sdv)"""
import json
import statistics as st
import sys

import sdv

runs = sys.argv[1] if len(sys.argv) > 1 else "/work/runs/mujoco-avx2/runs/hopper-medium/sdv"
env = sdv.Env("hopper")
out = {}
for s in (0, 1, 2):
    policy = sdv.Policy.load(f"{runs}/s{s}/seed{s}/policy.bin")
    r = sdv.evaluate(policy, "hopper", episodes=100, seed=1000 + s)
    scores = [env.normalised_score(x) for x in r["returns"]]
    full = [x for x, n in zip(scores, r["lengths"]) if n == env.max_episode_steps]
    fell = [(x, n) for x, n in zip(scores, r["lengths"]) if n < env.max_episode_steps]
    out[f"seed{s}"] = {
        "score": r["normalised_score"], "fell": r["terminated_fraction"], "mean_length": r["mean_length"],
        "full_length_score": st.mean(full) if full else None,
        "fallen_score": st.mean(x for x, _ in fell) if fell else None,
        "fallen_median_length": st.median(n for _, n in fell) if fell else None}
    o = out[f"seed{s}"]
    print(f"seed {s}: score {o['score']:.1f}, fell in {o['fell'] * 100:.0f}% of episodes, mean length "
          f"{o['mean_length']:.0f}; full-length episodes {o['full_length_score'] or float('nan'):.1f}, fallen ones "
          f"{o['fallen_score'] or float('nan'):.1f} (median length {o['fallen_median_length'] or 0:.0f})")
print(json.dumps(out, indent=1))
