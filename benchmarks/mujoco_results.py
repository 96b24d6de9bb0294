#!/usr/bin/env python3
"""Offline results on the MuJoCo locomotion tasks at a reduced budget: SDV, SDV-n (plain offline
MBPO) and behaviour cloning, 3 seeds each, on hopper-medium, walker2d-medium and
halfcheetah-medium-replay, with a markdown table of normalised scores (mean +- std over seeds)
beside the paper's numbers and one learning-curve PNG per task.

Every run is one `sdv_train` call with its own output directory, so the script resumes where it
stopped: finished runs (report.json present) are skipped, interrupted ones continue from their
checkpoint (`sdv_train --resume`). Runs go `--jobs` at a time (default 2, one per core, each with
--threads 1). The table records the commit, the machine and the budget.

Datasets: D4RL files if you have them (--datasets DIR holding <task>-v2.hdf5 or <task>.hdf5, e.g.
hopper-medium-v2.hdf5), otherwise generated here once with sdv_make_dataset (D4RL's recipe:
medium = SAC stopped at about a third of the expert return, medium-replay = its replay buffer).

    /usr/bin/python3 benchmarks/mujoco_results.py             # build/examples, results/mujoco
    /usr/bin/python3 benchmarks/mujoco_results.py --datasets ~/d4rl --out results/d4rl
    /usr/bin/python3 benchmarks/mujoco_results.py --tasks pendulum-medium-replay --model-steps 500 \\
        --epochs 3 --rollout-batch 1000   # a 2-minute smoke run on the built-in Pendulum

The default budget (per run: 20 000 model steps at model learning rate 1e-3, 40 epochs of 1 000
SAC steps, the paper's 50 000 rollout starts, 5 evaluation episodes) is sized so that all 27 runs
fit about 2 hours on 2 cores; the paper's budget is 500 000 model steps at 1e-4 and 1 000 epochs.
Scores at this budget are not the paper's.

Why 1e-3 for T and g at this budget: Adam moves each parameter by about lr per step, so in 20 000
steps at 1e-4 the models' learned log-std can fall by at most 2 from its initial 0. T's samples
stay noisy, the penalty lambda * |s' - mu_g(s)| dwarfs the reward, and SAC diverges: on
hopper-medium, seed 0, Q reached 2e6 and the score 3.3 at 1e-4, while at 1e-3 Q stayed bounded and
the policy scored up to 33. 10 000 rollout starts (instead of 50 000) diverged as well.
"""

import argparse
import datetime
import json
import os
import platform
import statistics
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# Paper, Table 1 (SDV, BC) and Table 3 (SDV-n), normalised scores.
PAPER = {
    "hopper-medium": {"sdv": "96.97 ± 2.49", "sdv-n": "1.9", "bc": "29.0"},
    "walker2d-medium": {"sdv": "89.08 ± 3.34", "sdv-n": "4.89", "bc": "6.6"},
    "halfcheetah-medium-replay": {"sdv": "55.26 ± 0.86", "sdv-n": "49.88", "bc": "38.4"},
}
VARIANTS = ["sdv", "sdv-n", "bc"]
LABEL = {"sdv": "SDV", "sdv-n": "SDV-n", "bc": "BC"}


def parse_args():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    p.add_argument("--bin-dir", default=os.path.join(ROOT, "build", "examples"),
                   help="where sdv_train and sdv_make_dataset are (default: build/examples)")
    p.add_argument("--out", default=os.path.join(ROOT, "results", "mujoco"), help="output directory")
    p.add_argument("--datasets", default="", help="directory of D4RL files (default: generate)")
    p.add_argument("--tasks", default=",".join(PAPER), help="comma-separated <env>-<kind> tasks")
    p.add_argument("--variants", default=",".join(VARIANTS), help="comma-separated variants")
    p.add_argument("--seeds", default="0,1,2")
    p.add_argument("--jobs", type=int, default=2, help="runs at a time (default 2)")
    p.add_argument("--model-steps", type=int, default=20000)
    p.add_argument("--epochs", type=int, default=40)
    p.add_argument("--steps-per-epoch", type=int, default=1000)
    p.add_argument("--rollout-batch", type=int, default=50000)
    p.add_argument("--model-lr", type=float, default=1e-3, help="T and g learning rate (default 1e-3; paper 1e-4)")
    p.add_argument("--eval-episodes", type=int, default=5)
    p.add_argument("--last", type=int, default=11,
                   help="score = mean of the last N evaluations of each seed, as the paper (default 11)")
    p.add_argument("--dry-run", action="store_true", help="print the commands only")
    a = p.parse_args()
    for name in ("jobs", "model_steps", "epochs", "steps_per_epoch", "rollout_batch", "eval_episodes", "last"):
        lo = 0 if name == "model_steps" else 1
        if getattr(a, name) < lo:
            p.error(f"--{name.replace('_', '-')} must be >= {lo}")
    if not (a.model_lr > 0 and a.model_lr < 1):
        p.error(f"--model-lr must be in (0, 1), got {a.model_lr}")
    for v in a.variants.split(","):
        if v not in ("sdv", "sdv-b", "sdv-p", "sdv-n", "bc"):
            p.error(f"unknown variant '{v}' (sdv, sdv-b, sdv-p, sdv-n, bc)")
    for t in a.tasks.split(","):
        if "-" not in t:
            p.error(f"task '{t}' is not <env>-<kind>")
    try:
        [int(s) for s in a.seeds.split(",")]
    except ValueError:
        p.error(f"--seeds must be comma-separated integers, got '{a.seeds}'")
    return a


def log(msg):
    print(f"[{datetime.datetime.now():%H:%M:%S}] {msg}", flush=True)


def split_task(task):
    env, _, kind = task.partition("-")
    return env, kind


def dataset_for(task, a):
    env, kind = split_task(task)
    if a.datasets:
        for name in (f"{task}-v2.hdf5", f"{task}.hdf5"):
            path = os.path.join(a.datasets, name)
            if os.path.exists(path):
                return path
        sys.exit(f"mujoco_results: no {task}-v2.hdf5 or {task}.hdf5 in {a.datasets}")
    out = os.path.join(a.out, "datasets")
    path = os.path.join(out, f"{env}-{kind}.hdf5")
    if not os.path.exists(path):
        cmd = [os.path.join(a.bin_dir, "sdv_make_dataset"), "--env", env, "--kind", kind, "--out", out]
        log("generating " + " ".join(cmd))
        if not a.dry_run:
            with open(os.path.join(a.out, f"make_dataset-{task}.log"), "w") as f:
                r = subprocess.run(cmd, stdout=f, stderr=subprocess.STDOUT)
            if r.returncode != 0 or not os.path.exists(path):
                sys.exit(f"mujoco_results: sdv_make_dataset failed for {task} (see {a.out}/make_dataset-{task}.log)")
    return path


def run_dir(a, task, variant, seed):
    return os.path.join(a.out, "runs", task, variant, f"s{seed}")


def seed_report(a, task, variant, seed):
    if getattr(a, "accepted", None) is not None and (task, variant, seed) not in a.accepted:
        return None  # a run with other settings, or one that failed: not in the table
    path = os.path.join(run_dir(a, task, variant, seed), f"seed{seed}", "report.json")
    if not os.path.exists(path):
        return None
    with open(path) as f:
        return json.load(f)


def one_run(a, task, variant, seed, dataset):
    d = run_dir(a, task, variant, seed)
    train = os.path.join(a.bin_dir, "sdv_train")
    env, _ = split_task(task)
    fresh = [train, "--env", env, "--dataset", dataset, "--preset", task, "--variant", variant,
             "--seeds", str(seed), "--out", d, "--threads", "1",
             "--model-steps", str(a.model_steps), "--epochs", str(a.epochs),
             "--steps-per-epoch", str(a.steps_per_epoch), "--rollout-batch", str(a.rollout_batch),
             "--eval-episodes", str(a.eval_episodes), "--model-lr", repr(a.model_lr)]
    args_txt = os.path.join(d, "args.txt")
    if os.path.exists(args_txt):
        # A run directory is resumed only with the settings it was started with: a changed budget
        # or binary directory must not mix into the table.
        with open(args_txt) as f:
            started = f.read().split("\n")[:-1]
        if started != fresh[1:]:
            return task, variant, seed, f"FAILED ({d} was started with other settings, see its args.txt: remove it or use another --out)", 0.0
        if seed_report(a, task, variant, seed) is not None:
            return task, variant, seed, "done before", 0.0
        cmd, how = [train, "--resume", d], "resumed"
    else:
        cmd, how = fresh, "ran"
    if a.dry_run:
        print(" ".join(cmd))
        return task, variant, seed, "dry run", 0.0
    os.makedirs(os.path.dirname(d), exist_ok=True)
    t0 = time.time()
    with open(d + ".log", "a") as f:
        r = subprocess.run(cmd, stdout=f, stderr=subprocess.STDOUT, env=dict(os.environ, OMP_NUM_THREADS="1"))
    if r.returncode != 0:
        return task, variant, seed, f"FAILED (exit {r.returncode}, see {d}.log)", time.time() - t0
    return task, variant, seed, how, time.time() - t0


def score_of(rep, last):
    scores = rep.get("eval_scores") or [rep["final_score"]]
    tail = scores[-last:]
    return sum(tail) / len(tail)


def mean_std(xs):
    if not xs:
        return "–"
    if len(xs) == 1:
        return f"{xs[0]:.1f} (1 seed)"
    return f"{statistics.mean(xs):.1f} ± {statistics.stdev(xs):.1f}"


def commit():
    try:
        h = subprocess.run(["git", "-C", ROOT, "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", ROOT, "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True).stdout.strip()
        return h + (" (with uncommitted changes)" if dirty else "")
    except OSError:
        return "unknown"


def machine():
    cpu = platform.processor() or "unknown CPU"
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} cores, {platform.system()} {platform.release()}"


def plot(a, task, variants, seeds):
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        log(f"no matplotlib for {sys.executable}: no PNG (Debian: python3-matplotlib, run with /usr/bin/python3)")
        return None
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for v in variants:
        reps = [r for r in (seed_report(a, task, v, s) for s in seeds) if r]
        if not reps:
            continue
        n = min(len(r["eval_scores"]) for r in reps)
        steps = reps[0]["eval_steps"][:n]
        mean = [statistics.mean(r["eval_scores"][i] for r in reps) for i in range(n)]
        lo = [min(r["eval_scores"][i] for r in reps) for i in range(n)]
        hi = [max(r["eval_scores"][i] for r in reps) for i in range(n)]
        ax.plot(steps, mean, label=f"{LABEL.get(v, v)} ({len(reps)} seeds)")
        ax.fill_between(steps, lo, hi, alpha=0.2)
    ax.set_xlabel("policy steps")
    ax.set_ylabel("normalised score")
    ax.set_title(task)
    ax.grid(alpha=0.3)
    ax.legend()
    path = os.path.join(a.out, f"curves-{task}.png")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def write_table(a, tasks, variants, seeds, started, wall):
    lines = ["# Offline results at a reduced budget", "",
             f"- commit: {commit()}",
             f"- machine: {machine()}",
             f"- budget per run: {a.model_steps} model steps (T, g learning rate {a.model_lr:g}), {a.epochs} epochs x {a.steps_per_epoch} SAC steps, "
             f"{a.rollout_batch} rollout starts, {a.eval_episodes} evaluation episodes, 1 thread, {a.jobs} runs at a time "
             "(paper: 500 000 model steps at 1e-4, 1 000 epochs, 50 000 starts)",
             f"- score: mean over the last {a.last} evaluations of each seed, then mean ± std over seeds {','.join(map(str, seeds))}",
             f"- started {started}, wall time of this invocation {wall / 60:.1f} min",
             "", "| task | " + " | ".join(LABEL.get(v, v) for v in variants) + " | " +
             " | ".join("paper " + LABEL.get(v, v) for v in variants) + " |",
             "|---|" + "---|" * (2 * len(variants))]
    for t in tasks:
        cells = []
        for v in variants:
            reps = [r for r in (seed_report(a, t, v, s) for s in seeds) if r]
            cells.append(mean_std([score_of(r, a.last) for r in reps]))
        paper = [PAPER.get(t, {}).get(v, "–") for v in variants]
        lines.append(f"| {t} | " + " | ".join(cells) + " | " + " | ".join(paper) + " |")
    lines.append("")
    for t in tasks:
        png = plot(a, t, variants, seeds)
        if png:
            lines.append(f"![{t}]({os.path.basename(png)})")
    path = os.path.join(a.out, "results.md")
    with open(path + ".tmp", "w") as f:
        f.write("\n".join(lines) + "\n")
    os.replace(path + ".tmp", path)
    return path


def main():
    a = parse_args()
    tasks, variants = a.tasks.split(","), a.variants.split(",")
    seeds = [int(s) for s in a.seeds.split(",")]
    for prog in ("sdv_train", "sdv_make_dataset"):
        if not os.access(os.path.join(a.bin_dir, prog), os.X_OK):
            sys.exit(f"mujoco_results: {prog} not found in {a.bin_dir} (build the examples, or pass --bin-dir)")
    os.makedirs(a.out, exist_ok=True)
    started = f"{datetime.datetime.now():%Y-%m-%d %H:%M}"
    t0 = time.time()
    datasets = {t: dataset_for(t, a) for t in tasks}
    todo = [(t, v, s) for t in tasks for v in variants for s in seeds]
    log(f"{len(todo)} runs, {a.jobs} at a time -> {a.out}")
    failed = 0
    a.accepted = set()
    with ThreadPoolExecutor(max_workers=a.jobs) as pool:
        futures = [pool.submit(one_run, a, t, v, s, datasets[t]) for t, v, s in todo]
        for i, fut in enumerate(futures, 1):
            t, v, s, how, secs = fut.result()
            failed += how.startswith("FAILED")
            if not how.startswith("FAILED"):
                a.accepted.add((t, v, s))
            rep = seed_report(a, t, v, s)
            score = f", score {score_of(rep, a.last):.1f}" if rep else ""
            log(f"{i}/{len(todo)} {t} {v} seed {s}: {how} ({secs / 60:.1f} min{score})")
    if a.dry_run:
        return 0
    path = write_table(a, tasks, variants, seeds, started, time.time() - t0)
    log(f"table: {path}")
    return 1 if failed else 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except KeyboardInterrupt:
        # The runs got the same SIGINT and saved their checkpoints.
        print("\nmujoco_results: interrupted; run the same command again to resume", file=sys.stderr)
        sys.exit(130)
