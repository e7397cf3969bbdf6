#!/usr/bin/env python3
"""Replays the recorded upstream PyBullet episodes (tests/data/pybullet_*.json)
through an mvrl_env binary and prints how far mvrl departs from them: the
tables of docs/bullet.md. Works with any mvrl build (to compare versions):

  python3 scripts/compare_pybullet_golden.py build/bin/mvrl_env

`mvrl_env rollout` writes the observation before each step, so RACECAR's
last observation (after step 21, which resets) is not in its output; the
RACECAR columns cover the reset and steps 1-20 (the unit test covers all 21).
"""
import csv
import json
import math
import os
import subprocess
import sys
import tempfile

DATA = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "data")


def rollout(binary, env, options, actions, tmp):
  acts = os.path.join(tmp, "actions.csv")
  out = os.path.join(tmp, "rollout.csv")
  with open(acts, "w") as f:
    for a in actions:
      f.write(",".join(repr(v) for v in a) + "\n")
  subprocess.run([binary, "rollout", "--env", env, "--seed", "0", "--actions", acts, "--out", out] + options,
                 check=True, capture_output=True)
  with open(out) as f:
    return list(csv.DictReader(f))


def hopper(binary, tmp):
  g = json.load(open(os.path.join(DATA, "pybullet_hopper.json")))
  print("Hopper: episode, length upstream/mvrl, max |obs| error over the first 10 steps, max |progress| error "
        "and its largest share of |upstream progress|, max |alive|, |electricity|, |joints_at_limit| error")
  for k, e in enumerate(g["episodes"]):
    rows = rollout(binary, "hopper", ["--init-joints", ",".join(repr(q) for q in e["init_joints"])], e["actions"], tmp)
    rows = [r for r in rows if r["episode"] == "0"]
    length = next((i + 1 for i, r in enumerate(rows) if r["terminated"] == "1"), None)
    obs_err = 0.0
    for t in range(1, min(len(e["obs"]), len(rows))):
      got = [float(rows[t]["obs_original_%d" % i]) for i in range(15)]
      obs_err = max(obs_err, max(abs(a - b) for a, b in zip(got, e["obs"][t])))
    errs = [0.0] * 4
    share = 0.0
    for t in range(min(len(rows), len(e["rewards"]))):
      for i, name in enumerate(["alive", "progress", "electricity", "joints_at_limit"]):
        d = abs(float(rows[t][name]) - e["rewards"][t][i])
        errs[i] = max(errs[i], d)
        if i == 1 and abs(e["rewards"][t][1]) > 0.05:
          share = max(share, d / abs(e["rewards"][t][1]))
    print("  %d  %d/%s  %.2g  %.3g (%.0f%%)  %.2g  %.2g  %.2g" % (k, e["length"], length, obs_err, errs[1], 100 * share,
                                                           errs[0], errs[2], errs[3]))


def racecar(binary, tmp):
  g = json.load(open(os.path.join(DATA, "pybullet_racecar.json")))
  print("RACECAR: run, max |ball in car frame| error (m) over reset and steps 1-20, the step, upstream's own "
        "nm-spread max over the same steps, first step over 0.1 m")
  for run in g["runs"]:
    rows = rollout(binary, "racecar", ["--ball", ",".join(repr(v) for v in run["ball"])], run["actions"], tmp)
    errs = []
    for t in range(min(21, len(rows))):
      got = (float(rows[t]["obs_original_0"]), float(rows[t]["obs_original_1"]))
      errs.append(math.hypot(got[0] - run["obs"][t][0], got[1] - run["obs"][t][1]))
    worst = max(range(len(errs)), key=lambda t: errs[t])
    over = next((t for t, e in enumerate(errs) if e > 0.1), -1)
    print("  %-12s %.3f  %2d  %.3f  %d" % (run["kind"], errs[worst], worst, max(run["upstream_spread"][:21]), over))


def main():
  binary = sys.argv[1] if len(sys.argv) > 1 else "build/bin/mvrl_env"
  with tempfile.TemporaryDirectory() as tmp:
    hopper(binary, tmp)
    racecar(binary, tmp)


if __name__ == "__main__":
  main()
