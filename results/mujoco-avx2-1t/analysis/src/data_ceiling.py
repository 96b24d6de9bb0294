#!/usr/bin/env python3
"""A dataset's episode scores against a run's evaluations in which no episode fell.

    PYTHONPATH=build/python python3 data_ceiling.py ENV DATA POLICY_CSV...

Prints the data's normalised episode scores (quantiles, best; all episodes and those that reach
the time limit) and, per run's policy.csv, the evaluations in which no episode ended by falling
(eval_terminated 0): how many, their mean, 90th percentile and best.
"""
import csv
import sys

import numpy as np
import sdv

if len(sys.argv) < 3:
    sys.exit(__doc__)
env = sdv.Env(sys.argv[1])
d = sdv.load_d4rl(sys.argv[2])
scores = np.array([env.normalised_score(r) for r in d.episode_returns()])
full = np.array([e - b == env.max_episode_steps for b, e in d.episodes()])
q = lambda s: " / ".join(f"{v:.1f}" for v in np.percentile(s, [10, 50, 90, 99])) + f", best {s.max():.1f}"
print(f"{sys.argv[2]} ({d.metadata.get('checksum')}), episode scores, 10% / 50% / 90% / 99%:")
print(f"  all {len(scores)} episodes: {q(scores)}; mean {scores.mean():.1f}, std {scores.std():.1f}")
if full.any():
    print(f"  the {full.sum()} that reach the {env.max_episode_steps}-step limit: {q(scores[full])}")
for path in sys.argv[3:]:
    rows = list(csv.DictReader(open(path)))
    s = np.array([float(r["normalised_score"]) for r in rows if float(r["eval_terminated"]) == 0])
    print(f"{path}: {len(s)} of {len(rows)} evaluations with no episode falling: mean {s.mean():.1f}, "
          f"90% {np.percentile(s, 90):.1f}, best {s.max():.1f}" if len(s) else f"{path}: every evaluation had a fall")
