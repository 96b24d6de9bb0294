#!/usr/bin/env python3
"""Plots learning curves (normalised score against policy steps) from a curves.csv written by
sdv_quickstart or sdv_train: one line per variant, mean over seeds with a min-max band."""
import csv
import sys
from collections import defaultdict

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt

VARIANTS = {0: "SDV", 1: "SDV-b", 2: "SDV-p", 3: "SDV-n", 4: "BC"}


def main(src, dst):
    curves = defaultdict(lambda: defaultdict(list))  # variant -> step -> scores over seeds
    with open(src) as f:
        for row in csv.DictReader(f):
            name = row["variant"]
            try:
                name = VARIANTS[int(float(name))]
            except (ValueError, KeyError):
                pass
            curves[name][int(float(row["step"]))].append(float(row["normalized_score"]))
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for name, by_step in curves.items():
        steps = sorted(by_step)
        mean = [sum(by_step[s]) / len(by_step[s]) for s in steps]
        ax.plot(steps, mean, label=name)
        ax.fill_between(steps, [min(by_step[s]) for s in steps], [max(by_step[s]) for s in steps], alpha=0.2)
    ax.set_xlabel("policy gradient steps")
    ax.set_ylabel("normalised score")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(dst, dpi=120)


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit("usage: plot_curves.py CURVES.csv OUT.png")
    main(sys.argv[1], sys.argv[2])
