#!/usr/bin/env python3
"""The PyTorch reference's phase 2 beside sdv's, from the same fit, per 100 epochs (issue 14).

    /usr/bin/python3 results/mujoco-hopper-torch-reference/compare.py [REFERENCE_policy.csv [SDV_policy.csv]]
    /usr/bin/python3 results/mujoco-hopper-torch-reference/compare.py --phase1 [REFERENCE_phase1.csv [SDV_models.csv]]

Defaults: this folder's spread-s0/policy.csv (full-s0/phase1.csv) and ../mujoco-hopper-spread's SDV
seed 0. Both are cut to the epochs (steps) both have. Phase 1: the reference's figures are on the
step's minibatch (mean V, weights at the cap, losses) and on every 50th data transition (T's and g's
errors, sigma); sdv's diag_* columns on a fixed sample of the data, its losses on the minibatch.
"""
import csv
import os
import sys

here = os.path.dirname(os.path.abspath(__file__))
SDV_RUN = os.path.join(here, "..", "mujoco-hopper-spread", "runs", "hopper-medium", "sdv", "s0", "seed0")
if len(sys.argv) > 1 and sys.argv[1] == "--phase1":
    ref_path = sys.argv[2] if len(sys.argv) > 2 else os.path.join(here, "full-s0", "phase1.csv")
    sdv_path = sys.argv[3] if len(sys.argv) > 3 else os.path.join(SDV_RUN, "models.csv")
    for p in (ref_path, sdv_path):
        if not os.path.isfile(p):
            sys.exit(f"compare.py: no such file: {p}")
    ours = {int(r["step"]): r for r in csv.DictReader(open(sdv_path))}
    pairs = [("mean V", "v_mean", "diag_v_mean"), ("T weights at cap", "w_T_cap", "diag_t_at_cap"),
             ("g weights at cap", "w_g_cap", "diag_g_at_cap"), ("T sigma", "T_std_mean", "diag_t_mean_std"),
             ("T loss", "T_loss", "t_loss"), ("g loss", "g_loss", "g_loss")]
    print("step      " + "".join(f"{label:>22s}" for label, _, _ in pairs) + "   (reference / sdv)")
    for r in csv.DictReader(open(ref_path)):
        o = ours.get(int(r["step"]))
        if o is None:
            continue
        print(f"{int(r['step']):<10d}" + "".join(f"{float(r[a]):>11.4g} /{float(o[b]):>9.4g}" for _, a, b in pairs))
    sys.exit(0)
ref_path = sys.argv[1] if len(sys.argv) > 1 else os.path.join(here, "spread-s0", "policy.csv")
sdv_path = sys.argv[2] if len(sys.argv) > 2 else os.path.join(SDV_RUN, "policy.csv")
for p in (ref_path, sdv_path):
    if not os.path.isfile(p):
        sys.exit(f"compare.py: no such file: {p}")
ref = list(csv.DictReader(open(ref_path)))
ours = list(csv.DictReader(open(sdv_path)))
n = min(len(ref), len(ours))
ref, ours = ref[:n], ours[:n]
columns = [  # (label, reference column, sdv column)
    ("score", "score", "normalised_score"),
    ("episode length", "eval_len", "eval_mean_length"),
    ("episodes falling", "eval_fell", "eval_terminated"),
    ("mean Q", "mean_q", "q_mean"),
    ("SAC alpha", "alpha", "alpha"),
    ("rollout model reward", "rollout_raw_reward", "rollout_raw_reward"),
    ("rollout penalty", "rollout_penalty", "rollout_penalty"),
]


def blocks(rows, key):
    v = [float(r[key]) for r in rows]
    return [sum(v[i:i + 100]) / len(v[i:i + 100]) for i in range(0, len(v), 100)]


print(f"{n} epochs; per 100 epochs (the last block may be shorter)")
for label, rk, sk in columns:
    fmt = ((lambda x: f"{x:.3g}") if label in ("SAC alpha", "episodes falling")
           else (lambda x: f"{x:.3f}") if label.startswith("rollout") else (lambda x: f"{x:.1f}"))
    print(f"{label:22s} reference {' / '.join(fmt(x) for x in blocks(ref, rk))}")
    print(f"{'':22s} sdv       {' / '.join(fmt(x) for x in blocks(ours, sk))}")
last = lambda rows, k: sum(float(r[k]) for r in rows[-11:]) / min(11, len(rows))  # noqa: E731
print(f"last 11 evaluations: reference {last(ref, 'score'):.1f}, sdv {last(ours, 'normalised_score'):.1f} (at epoch {n})")
