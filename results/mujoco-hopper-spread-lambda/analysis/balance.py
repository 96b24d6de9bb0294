"""The reward-penalty balance of hopper-medium SDV runs, per 200 epochs, from their archived logs:
the model's reward in rollouts, the penalty (lambda * distance), their difference, the critics'
mean Q, SAC's temperature, and the score. Question: does matching the balance of the 101.5 run
(the survivors file at reward scale 0.564) on the D4RL-level spread file (by lambda 1.5 instead
of 5) give its score?

    /usr/bin/python3 results/mujoco-hopper-spread-lambda/analysis/balance.py > results/mujoco-hopper-spread-lambda/analysis/balance.txt
"""
import csv
import glob
import os

HERE = os.path.dirname(os.path.abspath(__file__))
R = os.path.normpath(os.path.join(HERE, "..", ".."))
RUNS = [  # label (the file and its reward scale), lambda, log (seed 0 each)
    ("survivors file, scale 0.564 (IQL's rule)", 5, "mujoco-hopper-survivors/runs/hopper-medium/sdv/s0"),
    ("survivors file, scale 0.359 (old file's)", 5, "mujoco-hopper-survivors/oldscale/runs/hopper-medium/sdv/s0"),
    ("old 39.9 file (control), scale 0.359", 5, "mujoco-hopper-control/runs/hopper-medium/sdv/s0"),
    ("spread file, scale 0.341", 5, "mujoco-hopper-spread/runs/hopper-medium/sdv/s0"),
    ("spread file, scale 0.341", 1.5, "mujoco-hopper-spread-lambda/runs/hopper-medium/sdv@lambda=1.5/s0"),
    ("spread file, scale 0.341", 1, "mujoco-hopper-spread-lambda/runs/hopper-medium/sdv@lambda=1/s0"),
    ("spread file, scale 0.564 (fixed)", 5, "mujoco-hopper-spread-scale/runs/hopper-medium/sdv/s0"),
]


def mean(rows, key):
    return sum(float(r[key]) for r in rows) / len(rows)


for label, lam, d in RUNS:
    logs = glob.glob(os.path.join(R, d, "seed*", "policy.csv"))
    if not logs:
        print(f"{label}, lambda {lam}: no log archived yet\n")
        continue
    rows = list(csv.DictReader(open(logs[0])))
    print(f"{label}, lambda {lam}: {len(rows)} epochs ({os.path.relpath(logs[0], R)})")
    print("  epochs     score  model_r  penalty  r-pen   mean_Q  sac_alpha  eval_len")
    for a in range(0, len(rows), 200):
        ch = rows[a:a + 200]
        r, p = mean(ch, "rollout_raw_reward"), mean(ch, "rollout_penalty")
        print(f"  {a + 1:4d}-{a + len(ch):<4d} {mean(ch, 'normalised_score'):6.1f} {r:8.3f} {p:8.3f} {r - p:6.3f} "
              f"{mean(ch, 'q_mean'):8.1f} {mean(ch, 'alpha'):10.4f} {mean(ch, 'eval_mean_length'):8.0f}")
    print()
