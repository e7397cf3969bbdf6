#!/usr/bin/env python3
"""Interactions to the threshold per method and view, under the paper's two
counts, from a policy-learning experiment's run directory.

  scripts/fig5_counts.py RUN_ROOT [RUN_ROOT...] [--baseline ppo]

RUN_ROOT is what mvrl_policy_learning wrote (RUN_ROOT/<method>/seed_<s>/
summary.json). Counts:
  all     every environment interaction of the method (random rollouts,
          every agent and view);
  view    the interactions in which that view was observed: for MV-PT's
          target view its random rollouts and target episodes (the few-shot
          cost), for PPO per view that view's own agent.
Prints a markdown table: per method and view, the seeds reaching the
threshold in that view and the mean of each count over those seeds, then the
ratio baseline / method (how many times fewer interactions the method
needed) under both counts, where both reached it.
"""
import json
import os
import sys


def load_runs(roots):
    runs = {}  # method -> list of summaries
    for root in roots:
        for method in sorted(os.listdir(root)):
            mdir = os.path.join(root, method)
            if not os.path.isdir(mdir):
                continue
            for seed in sorted(os.listdir(mdir)):
                path = os.path.join(mdir, seed, "summary.json")
                if seed.startswith("seed_") and os.path.exists(path):
                    with open(path) as f:
                        runs.setdefault(method, []).append(json.load(f))
    return runs


def mean(xs):
    return sum(xs) / len(xs) if xs else None


def fmt(x):
    return "-" if x is None else f"{x:,.0f}"


def main(argv):
    baseline = "ppo"
    roots = []
    i = 1
    while i < len(argv):
        if argv[i] == "--baseline":
            baseline = argv[i + 1]
            i += 2
        elif argv[i] in ("-h", "--help"):
            print(__doc__)
            return 0
        else:
            roots.append(argv[i])
            i += 1
    if not roots:
        print(__doc__, file=sys.stderr)
        return 2
    runs = load_runs(roots)
    if not runs:
        print("error: no <method>/seed_<s>/summary.json under " + ", ".join(roots), file=sys.stderr)
        return 2
    views = sorted({v for rs in runs.values() for r in rs for v in r.get("final_eval_return", {}) if v != "mean"})
    table = {}  # (method, view) -> (reached, seeds, mean all, mean view)
    for method, rs in runs.items():
        for v in views:
            hit = [r["threshold_per_view"][v] for r in rs if v in r.get("threshold_per_view", {})]
            table[(method, v)] = (len(hit), len(rs), mean([h["interactions"] for h in hit]),
                                  mean([h["view_interactions"] for h in hit]))
    print("| method | view | seeds at the threshold | interactions (all) | interactions with this view |"
          f" {baseline} / method (all) | {baseline} / method (with this view) |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for method in sorted(runs):
        for v in views:
            n, seeds, a, w = table[(method, v)]
            base = table.get((baseline, v))
            ratio_a = ratio_w = "-"
            if base and base[2] and a:
                ratio_a = f"{base[2] / a:.1f}x"
            if base and base[3] and w:
                ratio_w = f"{base[3] / w:.1f}x"
            print(f"| {method} | {v} | {n}/{seeds} | {fmt(a)} | {fmt(w)} | {ratio_a} | {ratio_w} |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
