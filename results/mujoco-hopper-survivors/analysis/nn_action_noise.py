# cd /work/runs && /usr/bin/python3 /work/main/results/mujoco-hopper-survivors/analysis/nn_action_noise.py (bitwise: numpy seed 0)
"""Action noise of a dataset's behaviour, from the data alone: for 20 000 random transitions, the
data's action against the action at the nearest other state (z-scored with the old file's
statistics, other episode), and that neighbour's distance."""
import sys
import h5py, numpy as np
from scipy.spatial import cKDTree
ref = h5py.File('datasets-avx2/hopper-medium.hdf5', 'r')['observations'][:]
mu, sd = ref.mean(0), ref.std(0) + 1e-6
rng = np.random.default_rng(0)
for name, p in [('old39.9', 'datasets-avx2/hopper-medium.hdf5'), ('d45.5', 'datasets-avx2-s1000-c1000/hopper-medium.hdf5'),
                ('spread45.1', 'datasets-native-seed1/hopper-medium.hdf5'), ('survivors-removed', 'datasets-survivors-removed/hopper-medium.hdf5')]:
    f = h5py.File(p, 'r'); o = (f['observations'][:] - mu) / sd; a = f['actions'][:]
    done = f['terminals'][:] | f['timeouts'][:]
    ep = np.r_[0, np.cumsum(done)[:-1]]
    tree = cKDTree(o)
    q = rng.choice(len(o), 20000, replace=False)
    d, idx = tree.query(o[q], k=8)
    out_d, out_da = [], []
    for row, (dd, ii) in enumerate(zip(d, idx)):
        for dist, j in zip(dd, ii):
            if ep[j] != ep[q[row]]:
                out_d.append(dist); out_da.append(np.mean((a[j] - a[q[row]]) ** 2)); break
    out_d, out_da = np.array(out_d), np.array(out_da)
    close = out_d < np.median(out_d)
    print(f"{name:18s} neighbour found {len(out_d)}; median distance {np.median(out_d):.3f}; "
          f"mean sq action diff {out_da.mean():.4f} (closer half {out_da[close].mean():.4f})")
