#!/usr/bin/env python3
"""RACECAR's constraint solver: how few Gauss-Seidel sweeps per physics step
still follow upstream PyBullet's recorded trajectories, and what each costs.

  python3 scripts/bench/racecar_solver.py [build/bin/mvrl_env] [--iterations 50,30,10,1] [--bench-steps 210] [--rounds 3]

For each solver_iterations N (env option; 50 is upstream's and the default)
it replays the 9 recorded episodes of tests/data/pybullet_racecar.json through
`mvrl_env rollout --option solver_iterations=N` and applies the golden test's
tolerances (tests/test_bullet_envs.cpp, "racecar: the ball in the car frame
follows upstream PyBullet within its own chaos"): the settled car within
1e-5 m, the first step within 0.05 m, the ball in the car frame and the
reward within 0.1 m + twice upstream's own nm-spread at every step, the done
flags equal. (`mvrl_env rollout` writes the observation before each step, so
the check covers the reset and steps 1-20 of the observations, all 21
rewards and done flags; the unit test also checks the 21st observation.)
Then it times `mvrl_env bench --env racecar` at every N (one env, one
thread, per CPU second) side by side with the first setting (upstream's 50
sweeps by default) on the other core, and prints the ratio of the two: this
shared machine's speed moves by up to 2x within minutes, and the two
processes of a pair see the same machine. Needs both cores to itself.
"""
import argparse
import csv
import json
import math
import os
import statistics
import subprocess
import tempfile

DATA = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "tests", "data", "pybullet_racecar.json")


def rollout(binary, run, iterations, tmp):
  acts = os.path.join(tmp, "actions.csv")
  out = os.path.join(tmp, "rollout.csv")
  with open(acts, "w") as f:
    for a in run["actions"]:
      f.write(",".join(repr(v) for v in a) + "\n")
  subprocess.run([binary, "rollout", "--env", "racecar", "--seed", "0", "--actions", acts, "--out", out,
                  "--ball", ",".join(repr(v) for v in run["ball"]), "--option", "solver_iterations=%d" % iterations],
                 check=True, capture_output=True)
  with open(out) as f:
    return [r for r in csv.DictReader(f) if r["episode"] == "0"]


def check(binary, golden, iterations, tmp):
  """Returns (failed checks, checks, worst error / tolerance, per-run max error, solver sweeps per physics step)."""
  failed = checks = 0
  sweeps = []
  worst_ratio = 0.0
  per_run = []
  for run in golden["runs"]:
    rows = rollout(binary, run, iterations, tmp)
    spread = run["upstream_spread"]
    n = min(len(rows), len(run["obs"]))
    if n < 21:
      raise SystemExit("racecar rollout at %d iterations gave %d rows, expected 21" % (iterations, n))
    errs = []
    for t in range(n):
      got = (float(rows[t]["obs_original_0"]), float(rows[t]["obs_original_1"]))
      errs.append(math.hypot(got[0] - run["obs"][t][0], got[1] - run["obs"][t][1]))
    per_run.append(max(errs))
    sweeps += [float(r["solver_sweeps"]) for r in rows]
    tests = [(errs[0], 1e-5), (errs[1], 0.05)]
    tests += [(errs[t], 0.1 + 2 * spread[t]) for t in range(n)]
    # Step t's reward is the reward after the observation t + 1 (upstream's spread at t + 1).
    tests += [(abs(float(rows[t]["reward"]) - run["reward"][t]), 0.1 + 2 * spread[t + 1]) for t in range(n)]
    for err, tol in tests:
      checks += 1
      failed += not (err < tol)  # as the C++ CHECK(off < tol): a NaN fails
      worst_ratio = max(worst_ratio, err / tol) if err == err else float("inf")
    done = [rows[t]["terminated"] == "1" for t in range(n)]
    checks += 1
    failed += done != run["done"][:n]
  return failed, checks, worst_ratio, per_run, sum(sweeps) / len(sweeps)


def bench_pair(binary, iterations, reference, steps):
  """Times iterations and reference side by side, one process on each of two
  cores at once: both see the machine in the same state. Returns each one's
  single-env steps per CPU second."""
  def start(n):
    return subprocess.Popen([binary, "bench", "--env", "racecar", "--steps", str(steps), "--num-envs", "1",
                             "--threads", "1", "--option", "solver_iterations=%d" % n],
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
  procs = [start(iterations), start(reference)]
  speeds = []
  for p in procs:
    out, _ = p.communicate()
    if p.returncode != 0:
      raise SystemExit("mvrl_env bench failed (exit %d)" % p.returncode)
    speeds.append(json.loads(out.strip().splitlines()[-1])["single_env_steps_per_cpu_s"])
  return speeds[0], speeds[1]


def main():
  p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
  p.add_argument("binary", nargs="?", default="build/bin/mvrl_env")
  p.add_argument("--iterations", default="50,100,45,40,30,20,10,5,1")
  p.add_argument("--bench-steps", type=int, default=210)
  p.add_argument("--rounds", type=int, default=3)
  a = p.parse_args()
  levels = [int(x) for x in a.iterations.split(",")]
  if any(n < 1 for n in levels):
    raise SystemExit("--iterations: every value must be at least 1")
  if a.rounds < 1 or a.bench_steps < 1:
    raise SystemExit("--rounds and --bench-steps must be at least 1")
  golden = json.load(open(DATA))
  checked = {}
  with tempfile.TemporaryDirectory() as tmp:
    for n in levels:
      checked[n] = check(a.binary, golden, n, tmp)
  # This machine's speed moves by up to 2x within minutes, so each setting
  # runs side by side with the reference (the first setting) on the other
  # core, and its speed is taken against the reference's in the same pair.
  speeds = {n: [] for n in levels}
  ratios = {n: [] for n in levels}
  for r in range(a.rounds):
    for n in levels:
      mine, ref = bench_pair(a.binary, n, levels[0], a.bench_steps)
      speeds[n].append(mine)
      ratios[n].append(mine / ref)
  median = statistics.median
  print("solver_iterations | solver sweeps per physics step (Bullet's count) | failed checks (of all) | "
        "worst error / tolerance | max ball error per run (m) | "
        "env steps per CPU s (median of %d pairs; range) | speed against %d sweeps beside it (median)" % (a.rounds, levels[0]))
  print("--- | --- | --- | --- | --- | --- | ---")
  for n in levels:
    failed, checks, ratio, per_run, sweeps = checked[n]
    print("%d | %.1f | %d (%d) | %.2f | %s | %.0f (%.0f-%.0f) | %.2fx" %
          (n, sweeps, failed, checks, ratio, " ".join("%.3f" % e for e in per_run), median(speeds[n]), min(speeds[n]),
           max(speeds[n]), median(ratios[n])))


if __name__ == "__main__":
  main()
