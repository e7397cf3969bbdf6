#!/usr/bin/python3
"""Why does MV-PT's policy not transfer? Its latents along the trained policy's own trajectories.

Runs a trained MV-PT policy (a file written by mvrl_export) in the env of its
run with every view observed, acting on the policy view, and at every step
infers each view's latent (the posterior mean the exported module computes)
from the same frame. Prints, per view: the distance between its latent and
the policy view's, relative to the spread of the policy view's latent over
the trajectory (0: the views agree; 1: as far apart as two random states of
the trajectory), the part of that distance the latents' means explain, and
how far the action the policy would take from that view is from the one it
takes (relative to the actions' spread; for a Discrete action, how often
they differ).

    mvrl_export RUN --method mv-pt --seed S --out policy.pt
    PYTHONPATH=build/python scripts/latent_alignment.py RUN/mv-pt/seed_S/config.json policy.pt [--episodes 3]
"""
import argparse
import json
import sys

import numpy as np
import torch

import mvrl


def latent(module, v, x):
    """The exported module's posterior mean for view v (the code mvrl_export writes)."""
    a = lambda name: getattr(module, f"view{v}_{name}")
    h = (x - a("mean")) / a("scale")
    k = 0
    while hasattr(module, f"view{v}_encoder_{k}_w"):
        h = torch.relu(torch.nn.functional.linear(h, a(f"encoder_{k}_w"), a(f"encoder_{k}_b")))
        k += 1
    return torch.nn.functional.linear(h, a("posterior_mean_w"), a("posterior_mean_b"))


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("config", help="the run's config.json")
    p.add_argument("policy", help="the mvrl_export file of that run")
    p.add_argument("--episodes", type=int, default=3)
    p.add_argument("--seed", type=int, default=12345)
    a = p.parse_args()
    module = torch.jit.load(a.policy)
    if getattr(module, "stateful", False):
        # The per-view latents below are the unfiltered encoders'; a filtering posterior's need its memory.
        sys.exit(f"{a.policy}: a stateful policy (recurrent PPO or MV-PT's filtering posterior); "
                 "this script reads feed-forward MV-PT exports only")
    names = list(module.view_names)
    cfg = json.load(open(a.config))
    env = mvrl.make(config=mvrl.env_section(config=cfg, schedule="all"))
    policy_view = cfg.get("mv-pt", {}).get("policy_view", 0)
    V = len(names)
    lat = {v: [] for v in range(V)}
    act = {v: [] for v in range(V)}
    returns = []
    for e in range(a.episodes):
        obs, _ = env.reset(seed=a.seed + e)
        done, ret = False, 0.0
        while not done:
            views = [torch.as_tensor(obs[n], dtype=torch.float32).reshape(1, -1) for n in names]
            with torch.no_grad():
                for v in range(V):
                    present = torch.zeros(1, V, dtype=torch.uint8)
                    present[0, v] = 1
                    lat[v].append(latent(module, v, views[v])[0].numpy())
                    act[v].append(np.atleast_1d(module(views, present)[0].numpy()))
            a0 = act[policy_view][-1]
            obs, r, term, trunc, _ = env.step(int(a0[0]) if a0.dtype.kind == "i" else a0)
            ret += r
            done = term or trunc
        returns.append(ret)
    z0 = np.array(lat[policy_view])
    a0 = np.array(act[policy_view])
    spread = np.sqrt(((z0 - z0.mean(0)) ** 2).sum(1).mean())
    discrete = a0.dtype.kind == "i"
    a_spread = 1.0 if discrete else np.sqrt(((a0 - a0.mean(0)) ** 2).sum(1).mean())
    print(f"{len(z0)} steps over {a.episodes} episodes acting in view {names[policy_view]!r}: "
          f"return {np.mean(returns):.1f}; latent spread {spread:.3f}" +
          ("" if discrete else f", action spread {a_spread:.3f}"))
    action_col = "steps where the action differs" if discrete else "action distance / spread"
    print(f"| view | latent distance / spread | of it, the mean offset | per-dimension correlation with the policy view (median) | {action_col} |")
    print("| --- | --- | --- | --- | --- |")
    for v in range(V):
        z = np.array(lat[v])
        d = np.sqrt(((z - z0) ** 2).sum(1).mean()) / spread
        offset = np.sqrt(((z.mean(0) - z0.mean(0)) ** 2).sum()) / spread
        corr = [np.corrcoef(z[:, k], z0[:, k])[0, 1] for k in range(z.shape[1])]
        av = np.array(act[v])
        ad = (av != a0).any(1).mean() if discrete else np.sqrt(((av - a0) ** 2).sum(1).mean()) / a_spread
        print(f"| {names[v]} | {d:.3f} | {offset:.3f} | {np.median(corr):.3f} | {ad:.3f} |")


if __name__ == "__main__":
    main()
