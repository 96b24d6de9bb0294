#!/usr/bin/env python3
"""BC's halfcheetah-medium-replay evaluations are bimodal: which episodes get going, and the data.

    PYTHONPATH=build/python OMP_NUM_THREADS=1 python3 bc_starts.py DATA EPISODES SEED POLICY...

Runs each policy (deterministic, as sdv_train evaluates) on EPISODES fresh episodes (reset seeds
SEED, SEED+1, ...) and sorts them by normalised score into those that stand (score < 10) and those
that run (score >= 10), with the forward velocity (observation 8) each kind holds over steps
100-999 and how many episodes flipped over (|root angle, observation 1| > pi/2 at some step); then
the dataset's episodes by the same split, in order of collection.
"""
import sys

import numpy as np
import sdv

STAND = 10.0  # a score under this is a cheetah that never got going (random: 0, the data's median 30)


def episodes(policy, env, n, seed):
    rows = []
    for e in range(n):
        obs, _ = env.reset(seed=seed + e)
        ret, vel, flipped = 0.0, [], False
        for t in range(env.max_episode_steps):
            obs, r, term, trunc, _ = env.step(policy.act(np.asarray(obs, np.float32)))
            ret += r
            flipped |= abs(obs[1]) > np.pi / 2
            if t >= 100:
                vel.append(obs[8])
            if term or trunc:
                break
        rows.append((env.normalised_score(ret), float(np.mean(vel)) if vel else float("nan"), flipped))
    return np.array(rows)


def split(scores):
    stand, run = scores[scores < STAND], scores[scores >= STAND]
    return (f"{len(stand)} of {len(scores)} stand ({100 * len(stand) / len(scores):.0f}%; mean "
            f"{stand.mean() if len(stand) else float('nan'):.1f}), the rest run (mean "
            f"{run.mean() if len(run) else float('nan'):.1f}, min {run.min() if len(run) else float('nan'):.1f})")


def main(argv):
    if len(argv) < 5:
        sys.exit(__doc__)
    data, n, seed, policies = argv[1], int(argv[2]), int(argv[3]), argv[4:]
    env = sdv.Env("halfcheetah")
    print(f"{n} deterministic episodes per policy, reset seeds {seed}..{seed + n - 1}; stand: score < {STAND:g}")
    for path in policies:
        rows = episodes(sdv.Policy.load(path), env, n, seed)
        s, v, f = rows[:, 0], rows[:, 1], rows[:, 2] > 0
        print(f"\n{path}\n  score {s.mean():.1f} over all {n}; {split(s)}")
        print(f"  forward velocity over steps 100-999: standing {np.nanmean(v[s < STAND]) if (s < STAND).any() else float('nan'):.2f}, "
              f"running {np.nanmean(v[s >= STAND]) if (s >= STAND).any() else float('nan'):.2f}; flipped over: {(f & (s < STAND)).sum()} standing, {(f & (s >= STAND)).sum()} running")
    d = sdv.load_d4rl(data)
    sc = np.array([env.normalised_score(r) for r in d.episode_returns()])
    print(f"\n{data} ({d.metadata.get('checksum')}): {len(sc)} episodes, score {sc.mean():.1f}; {split(sc)}")
    for i in range(0, len(sc), 40):
        print(f"  episodes {i}-{min(i + 40, len(sc)) - 1}: mean {sc[i:i + 40].mean():.1f}, standing {(sc[i:i + 40] < STAND).sum()}")


if __name__ == "__main__":
    main(sys.argv)
