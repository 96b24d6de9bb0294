#!/usr/bin/env python3
"""Writes a copy of a halfcheetah dataset without its standing episodes (score < 10).

    PYTHONPATH=build/python python3 drop_standing.py IN.hdf5 OUT.hdf5

The test of bc_starts.py's reading: if BC's standing episodes come from the data's, BC on this
copy should run from every start.
"""
import sys

import numpy as np
import sdv

if len(sys.argv) != 3:
    sys.exit(__doc__)
d = sdv.load_d4rl(sys.argv[1])
env = sdv.Env(d.metadata["env"])
keep = [i for (b, e), r in zip(d.episodes(), d.episode_returns()) if env.normalised_score(r) >= 10
        for i in range(b, e)]
rows = lambda a: np.ascontiguousarray(np.asarray(a)[keep])  # the module's arrays are (N, dim)
out = sdv.Dataset(rows(d.observations), rows(d.actions), rows(d.rewards), rows(d.next_observations),
                  rows(d.terminals), rows(d.timeouts), env=d.metadata["env"], kind=d.metadata["kind"],
                  seed=d.metadata["seed"])
sc = np.array([env.normalised_score(r) for r in out.episode_returns()])
print(f"{sys.argv[1]}: {len(d)} transitions -> {len(out)} ({len(sc)} episodes, score {sc.mean():.1f}, min {sc.min():.1f})")
out.save_d4rl(sys.argv[2])
