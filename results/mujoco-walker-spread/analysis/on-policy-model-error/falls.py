#!/usr/bin/env python3
"""How a walker2d policy falls: its first episode from reset seed 0, deterministic actions, step by
step (height, torso pitch, the pitch's true rate and the rate the observation shows, clipped at
+-10 as in Gym v3). Needs sdv's Python module (PYTHONPATH=build/python).

    PYTHONPATH=build/python /usr/bin/python3 falls.py POLICY.bin [POLICY.bin ...]
"""
import sys

import numpy as np
import sdv

DT = 0.008  # walker2d: 4 frames of 0.002 s

for path in sys.argv[1:]:
    policy = sdv.Policy.load(path)
    env = sdv.Env("walker2d")
    out = env.reset(seed=0)
    obs = out[0] if isinstance(out, tuple) else out
    print(path)
    for t in range(1000):
        action = np.asarray(policy.act(np.asarray(obs, dtype=np.float32))).reshape(-1)
        prev = obs
        obs, reward, terminated, truncated = env.step(action)[:4]
        print("  step %2d  height %.3f  pitch %+.3f  pitch rate %+6.1f (observed %+6.2f)  reward %+.2f  action %s%s"
              % (t + 1, obs[0], obs[1], (obs[1] - prev[1]) / DT, obs[10], reward,
                 np.array2string(action, precision=2, suppress_small=True), "  fell" if terminated else ""))
        if terminated or truncated or t >= 14:
            break
