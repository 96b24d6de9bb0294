"""The table of README.md from the sdv_fit_info JSON files beside it."""
import glob, json, os

here = os.path.dirname(os.path.abspath(__file__))
print("| run | λ | data: reward | data: penalty (s' from T) | data: shaped | policy: score (falls / episodes) "
      "| policy: reward | policy: penalty (s' from T) | T's RMS error, data / policy |")
print("|---|---|---|---|---|---|---|---|---|")
for path in sorted(glob.glob(os.path.join(here, "*.json"))):
    d = json.load(open(path))
    p = d["policy"]
    lam = d["lambda"]
    rms = lambda xs: (sum(x * x for x in xs[:-1]) / (len(xs) - 1)) ** 0.5  # states only; the last entry is the reward
    print(f"| {os.path.basename(path)[:-5]} | {lam:g} | {d['reward_mean']:.2f} | {lam * d['dist_sample']:.2f} "
          f"| {d['reward_mean'] - lam * d['dist_sample']:+.2f} | {p['score']:.1f} ({p['falls']} / {p['episodes']}) "
          f"| {p['reward_mean']:.2f} | {lam * p['dist_sample']:.2f} | {rms(d['t_rms']):.3f} / {rms(p['t_rms']):.3f} |")
