#!/usr/bin/env python3
"""Markdown tables of an ablation made by scripts/ablation.sh.

  scripts/ablation_table.py ROOT

ROOT/<variant>/<method>/seed_<s>/{summary.json,scalars.csv,config.json}.
MV-MB (mvrl_model_based): seeds solved, steps until success, best mean test
return, the model's open-loop RMSE after the last fit.
MV-PT (mvrl_policy_learning): per seed the final test return of the policy
view and the never-trained view, the best of the latter, how many
evaluations have the policy view at >= 500 and how many of those have the
other view within 10% of it (issue 19's transfer goal).
"""
import csv
import json
import os
import sys

POLICY_GOOD = 500.0   # Hopper: a policy view that hops
WITHIN = 0.9          # the never-trained view within 10% of the policy view


def read_scalars(path):
    series = {}
    with open(path) as f:
        for row in csv.DictReader(f):
            series.setdefault(row["tag"], []).append((int(row["step"]), float(row["value"])))
    return series


def seeds_of(method_dir):
    out = []
    for name in sorted(os.listdir(method_dir), key=lambda n: int(n[5:]) if n[5:].isdigit() else -1):
        d = os.path.join(method_dir, name)
        if name.startswith("seed_") and os.path.exists(os.path.join(d, "summary.json")):
            with open(os.path.join(d, "summary.json")) as f:
                summary = json.load(f)
            with open(os.path.join(d, "config.json")) as f:
                config = json.load(f)
            out.append((summary, read_scalars(os.path.join(d, "scalars.csv")), config))
    return out


def last(series, tag):
    values = series.get(tag)
    return values[-1][1] if values else None


def f2(x, digits=3):
    return "-" if x is None else f"{x:.{digits}f}"


def mean(xs):
    xs = [x for x in xs if x is not None]
    return sum(xs) / len(xs) if xs else None


def mvmb_row(variant, runs):
    solved = [s for s, _, _ in runs if s.get("solved_at_interactions") is not None]
    steps = ", ".join(str(s["solved_at_interactions"]) if s.get("solved_at_interactions") is not None
                      else f"> {s['interactions']}" for s, _, _ in runs)
    best = ", ".join(f2(max(v for _, v in sc.get("eval/return/mean", [(0, 0.0)])), 1) for _, sc, _ in runs)
    rmse = lambda tag: f2(mean([last(sc, tag) for _, sc, _ in runs]))
    horizon = max((int(t.rsplit("_", 1)[1]) for _, sc, _ in runs for t in sc
                   if t.startswith("model/open_loop_rmse_") and t.rsplit("_", 1)[1] != "1"), default=None)
    long_tag = f"model/open_loop_rmse_{horizon}" if horizon else None
    wall = mean([s.get("wall_time_s") for s, _, _ in runs])
    return (f"| {variant} | {len(solved)}/{len(runs)} | {steps} | {best} | {rmse('model/open_loop_rmse_1')} | "
            f"{rmse(long_tag) if long_tag else '-'} | {rmse(f'model/hold_rmse_{horizon}') if horizon else '-'} | "
            f"{f2(wall, 0)} |")


def mvpt_rows(variant, runs):
    rows = []
    for summary, sc, config in runs:
        names = [v["name"] for v in config["env"]["views"]]
        policy = names[config["mv-pt"].get("policy_view", 0)]
        others = [n for n in names if n != policy]
        target = others[0]
        p = dict(sc.get(f"eval/return/{policy}", []))
        t = dict(sc.get(f"eval/return/{target}", []))
        steps = sorted(set(p) & set(t))
        good = [k for k in steps if p[k] >= POLICY_GOOD]
        within = [k for k in good if t[k] >= WITHIN * p[k]]
        final = summary["final_eval_return"]
        rows.append(f"| {variant} | {summary['seed']} | {final[policy]:.0f} / {final[target]:.0f} | "
                    f"{max(t.values()):.0f} | {len(good)} | {len(within)} | {summary['wall_time_s']:.0f} |")
    return rows


def main(argv):
    if len(argv) != 2:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    root = argv[1]
    mvmb, mvpt = [], []
    for variant in sorted(os.listdir(root), key=lambda v: (v != "default", v != "paper", v)):
        vdir = os.path.join(root, variant)
        if not os.path.isdir(vdir):
            continue
        for method in ("mv-mb", "mv-pt"):
            mdir = os.path.join(vdir, method)
            if os.path.isdir(mdir):
                runs = seeds_of(mdir)
                if runs:
                    (mvmb if method == "mv-mb" else mvpt).append((variant, runs))
    if mvmb:
        print("| variant | seeds solved | steps until success | best mean test return | open-loop RMSE, 1 step | "
              "open-loop RMSE, H steps | holding frame 0, H steps | wall-clock per seed (s) |")
        print("| --- | --- | --- | --- | --- | --- | --- | --- |")
        for variant, runs in mvmb:
            print(mvmb_row(variant, runs))
    if mvpt:
        if mvmb:
            print()
        print("| variant | seed | final policy view / other view | best other view | "
              f"evaluations with the policy view >= {POLICY_GOOD:.0f} | of those, other view within 10% | wall-clock (s) |")
        print("| --- | --- | --- | --- | --- | --- | --- |")
        for variant, runs in mvpt:
            for row in mvpt_rows(variant, runs):
                print(row)
    if not mvmb and not mvpt:
        print(f"ablation_table.py: no finished runs under {root}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
