#!/usr/bin/env python3
"""Summarise phase-2 draws from one phase-1 fit (issue 14 diagnosis), one table row per draw:
whether the divergence guard stopped it and in which epoch, when the policy first stood (an
evaluation above 50), how often all 10 evaluation episodes fell in epochs 1-50, mean scores over
epochs 26-50, 51-100 and 90-100 (the last 11 of 100), and the largest rollout penalty (epochs 20-35)
and lowest policy entropy (epochs 11-35), where the diverging draws leave the others.

    summarise.py [--epochs N] DRAW_DIR [DRAW_DIR ...]
        (each DRAW_DIR holds one draw's policy.csv, and diverged.json where the guard stopped it,
        directly or in its seed*/ folder; --epochs N reads only the first N epochs of each, so that
        a 1000-epoch run compares with 100-epoch draws)
"""
import csv
import glob
import json
import os
import sys


def mean(xs):
    return sum(xs) / len(xs) if xs else float("nan")


def fmt(v):
    if v is None:
        return "–"
    return f"{v:.1f}" if isinstance(v, float) else str(v)


def one(draw_dir, epochs):
    where = draw_dir if os.path.exists(os.path.join(draw_dir, "policy.csv")) else \
        sorted(glob.glob(os.path.join(draw_dir, "seed*")))[0]
    with open(os.path.join(where, "policy.csv")) as f:
        rows = list(csv.DictReader(f))[:epochs]
    col = lambda k: [float(r[k]) for r in rows]  # noqa: E731
    score, fell, pen, ent = col("normalised_score"), col("eval_terminated"), col("rollout_penalty"), col("entropy")
    diverged = os.path.exists(os.path.join(where, "diverged.json"))
    if diverged:
        with open(os.path.join(where, "diverged.json")) as f:
            stopped = f"epoch {json.load(f)['epochs_done'] + 1}"
    name = os.path.basename(os.path.normpath(draw_dir))
    return [name, stopped if diverged else "no",
            next((i + 1 for i, s in enumerate(score) if s > 50), None),
            sum(x == 1 for x in fell[:50]),
            mean(score[25:50]) if len(score) > 25 else None,
            mean(score[50:100]) if len(score) > 50 else None,
            mean(score[89:100]) if len(score) >= 100 else None,
            f"{max(pen[19:35]):.2f}" if len(pen) > 19 else None,
            min(ent[10:35]) if len(ent) > 10 else None]


def main(argv):
    if len(argv) < 2 or argv[1] in ("-h", "--help"):
        print(__doc__)
        return 0 if len(argv) >= 2 else 2
    epochs = None
    if argv[1] == "--epochs":
        epochs = int(argv[2])
        argv = argv[2:]
    for d in argv[1:]:
        print("| " + " | ".join(fmt(v) for v in one(d, epochs)) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
