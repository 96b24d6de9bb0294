"""Makes /work/runs/datasets-survivors-removed/hopper-medium.hdf5: the old 39.9 hopper-medium file
without its episodes longer than 700 steps (see ../mujoco-hopper-survivors.sweep).

    PYTHONPATH=build/python /usr/bin/python3 results/mujoco-hopper-survivors/datasets/make.py
"""
import os

import h5py
import numpy as np
import sdv

SRC = "/work/runs/datasets-avx2/hopper-medium.hdf5"  # fnv1a64:a443aa853d4dd4a0
OUT = "/work/runs/datasets-survivors-removed/hopper-medium.hdf5"
MAX_LEN = 700
HOPPER_RANDOM, HOPPER_EXPERT = -20.272305, 3234.3  # D4RL's reference returns

f = h5py.File(SRC, "r")
done = f["terminals"][:] | f["timeouts"][:]
rewards = f["rewards"][:]
ends = np.flatnonzero(done)
starts = np.r_[0, ends[:-1] + 1]
keep = np.zeros(len(rewards), bool)
returns = []
for s, e in zip(starts, ends):
    if e - s + 1 <= MAX_LEN:
        keep[s:e + 1] = True
        returns.append(rewards[s:e + 1].sum())
returns = np.array(returns)
score = (returns.mean() - HOPPER_RANDOM) / (HOPPER_EXPERT - HOPPER_RANDOM) * 100
print(f"{len(returns)} episodes, {keep.sum()} transitions, returns {returns.mean():.1f} / {returns.std():.1f} / "
      f"{returns.min():.1f}-{returns.max():.1f}, data score {score:.2f}")
os.makedirs(os.path.dirname(OUT), exist_ok=True)
tmp = OUT + ".nometa.hdf5"
with h5py.File(tmp, "w") as g:
    for k in ["observations", "actions", "next_observations", "rewards", "terminals", "timeouts"]:
        g.create_dataset(k, data=f[k][:][keep])
    m = g.create_group("metadata")
    for k in ["env", "kind", "seed", "behavior_score"]:
        m[k] = f["metadata/" + k][()]
    m["data_score"] = score
sdv.load_d4rl(tmp).save_d4rl(OUT)  # adds metadata/checksum
os.remove(tmp)
print("wrote", OUT, h5py.File(OUT, "r")["metadata/checksum"][()].decode())
