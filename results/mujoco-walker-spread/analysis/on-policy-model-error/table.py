#!/usr/bin/env python3
"""One row per sdv_fit_info --policy JSON: the policy's score and falls, T's state error (RMS over the
dimensions) and the penalty on its own transitions against the data's, its action entries at the
bounds against the data's, and how many of its falls T's sample ends.  Usage: table.py FILE.json ..."""
import json, sys, math
def srms(t): return math.sqrt(sum(x*x for x in t[:-1])/(len(t)-1))
print("| policy | score | episodes | falls | T's error (data's) | penalty (data's) | actions at the bounds (data's) | falls T's sample ends |")
print("|---|---|---|---|---|---|---|---|")
for f in sys.argv[1:]:
    j = json.load(open(f)); p = j["policy"]; t = p["terminations"]
    name = f.rsplit("/", 1)[-1].replace(".json", "")
    print("| %s | %.1f | %d | %d | %.3f (%.3f) | %.2f (%.2f) | %.1f%% (%.1f%%) | %d of %d |" % (
        name, p["score"], p["episodes"], p["falls"], srms(p["t_rms"]), srms(j["t_rms"]), p["dist_sample"] * j["lambda"],
        j["dist_sample"] * j["lambda"], 100 * p["actions_at_bound"], 100 * p["data_actions_at_bound"],
        t["sample_ends_terminal"], t["terminal"]))
