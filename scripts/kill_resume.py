#!/usr/bin/env python3
"""Kill a training run at random moments with SIGKILL, resume it, and check
that the result equals an uninterrupted run.

  scripts/kill_resume.py [--config experiments/configs/cartpole_ppo.json]
                         [--trials 12] [--seed 1] [--work DIR] [--build DIR]
                         [--set KEY=VALUE]...

Runs the config once without interruption (the reference), then per trial:
starts a fresh run, SIGKILLs it at a uniformly random moment of the
reference's wall time, in every other trial kills the first resume too,
and resumes until the run finishes. A trial passes when every seed's
scalars.csv equals the reference row for row (wall time aside), every
summary.json equals it (timing aside), and every JSON and CSV file in the
run directory parses. Exits 0 when all trials pass.

Uses only the Python standard library (Debian's /usr/bin/python3).
"""
import argparse
import csv
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import time

TIMING_KEYS = {"wall_time_s", "eval_time_s", "training_interactions_per_s", "timing", "solved_at_wall_time_s"}


def rows(path):
    with open(path, newline="") as f:
        r = list(csv.reader(f))
    assert r and r[0] == ["wall_time", "step", "tag", "value"], path + ": bad header"
    return [tuple(x[1:]) for x in r[1:]]


def summary(path):
    with open(path) as f:
        s = json.load(f)
    return {k: v for k, v in s.items() if k not in TIMING_KEYS}


def seed_dirs(run):
    out = []
    for root, _, files in os.walk(run):
        if "scalars.csv" in files:
            out.append(os.path.relpath(root, run))
    return sorted(out)


def files_parse(run):
    """Every JSON and CSV file under `run` parses; returns the bad ones."""
    bad = []
    for root, _, files in os.walk(run):
        for name in files:
            p = os.path.join(root, name)
            try:
                if name.endswith(".json"):
                    with open(p) as f:
                        json.load(f)
                elif name.endswith(".csv"):
                    rows(p)
            except Exception as e:  # noqa: BLE001 - any failure to parse counts
                bad.append(f"{p}: {e}")
    return bad


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--config", default=os.path.join(here, "..", "experiments", "configs", "cartpole_ppo.json"))
    ap.add_argument("--trials", type=int, default=12)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--work", default="/tmp/mvrl_kill_resume")
    ap.add_argument("--build", default=os.environ.get("MVRL_BUILD", os.path.join(here, "..", "build")))
    ap.add_argument("--set", action="append", default=[], dest="overrides",
                    help="config override; default adds threads=1, checkpoint_every=4096, plot=false")
    a = ap.parse_args()
    exe = os.path.join(a.build, "bin", "mvrl_policy_learning")
    sets = ["threads=1", "checkpoint_every=4096", "plot=false"] + a.overrides
    setargs = [x for s in sets for x in ("--set", s)]
    rng = random.Random(a.seed)
    shutil.rmtree(a.work, ignore_errors=True)
    os.makedirs(a.work)
    log = open(os.path.join(a.work, "log.txt"), "w")

    def run(args, kill_after=None):
        """Runs exe with args; SIGKILLs it after kill_after seconds. Returns (status, seconds, killed)."""
        t0 = time.monotonic()
        p = subprocess.Popen([exe] + args, stdout=log, stderr=log)
        try:
            p.wait(timeout=kill_after)
            return p.returncode, time.monotonic() - t0, False
        except subprocess.TimeoutExpired:
            p.send_signal(signal.SIGKILL)
            p.wait()
            return p.returncode, time.monotonic() - t0, True

    ref = os.path.join(a.work, "reference")
    status, ref_s, _ = run([a.config, "--out", ref] + setargs)
    if status != 0:
        sys.exit(f"the reference run failed (status {status}); see {a.work}/log.txt")
    seeds = seed_dirs(ref)
    print(f"reference: {ref_s:.1f} s, runs {', '.join(seeds)}")

    passed = 0
    for t in range(a.trials):
        out = os.path.join(a.work, f"trial_{t}")
        kills = [rng.uniform(0.02, 0.98) * ref_s]
        if t % 2 == 1:
            kills.append(rng.uniform(0.02, 0.6) * ref_s)
        notes = []
        for i, k in enumerate(kills):
            fresh = not os.path.exists(os.path.join(out, "config.json"))
            args = ([a.config, "--out", out] + setargs) if fresh else ["--resume", out]
            status, s, killed = run(args, kill_after=k)
            notes.append(f"{'fresh' if fresh else 'resume'} killed at {s:.1f} s" if killed
                         else f"{'fresh' if fresh else 'resume'} finished before the kill ({status})")
            if not killed:
                break
        resumes = 0
        while not os.path.exists(os.path.join(out, "summary.json")):
            fresh = not os.path.exists(os.path.join(out, "config.json"))
            status, _, _ = run(([a.config, "--out", out] + setargs) if fresh else ["--resume", out])
            resumes += 1
            if status != 0 or resumes > 3:
                break
        problems = files_parse(out)
        if not os.path.exists(os.path.join(out, "summary.json")):
            problems.append(f"did not finish (last status {status})")
        elif summary(os.path.join(out, "summary.json")) != summary(os.path.join(ref, "summary.json")):
            problems.append("summary.json differs")
        for d in seeds:
            try:
                if rows(os.path.join(out, d, "scalars.csv")) != rows(os.path.join(ref, d, "scalars.csv")):
                    problems.append(f"{d}/scalars.csv differs")
                if summary(os.path.join(out, d, "summary.json")) != summary(os.path.join(ref, d, "summary.json")):
                    problems.append(f"{d}/summary.json differs")
            except (OSError, AssertionError) as e:
                problems.append(str(e))
        ok = not problems
        passed += ok
        print(f"trial {t}: {'; '.join(notes)}; {resumes} resume(s): "
              f"{'resumed equals uninterrupted' if ok else 'FAILED: ' + '; '.join(problems)}")
        sys.stdout.flush()
    print(f"trials {a.trials}, resumed equals uninterrupted: {passed}/{a.trials}")
    sys.exit(0 if passed == a.trials else 1)


if __name__ == "__main__":
    main()
