#!/usr/bin/env python3
"""PPO on multi-view Cartpole in plain PyTorch, CleanRL-style, over mvrl.make_vec.

The agent sees both views at once (the original state and the paper's noisy
view, concatenated: MV-MF), from mvrl's C++ envs stepped in C++ threads.

    PYTHONPATH=build/python python3 examples/python/ppo_cartpole.py [--seed 1] [--csv curve.csv]

Exits 0 once the mean of the last 20 training episodes reaches --target
(Cartpole-v0's 195), 1 if --total-steps run out first.
"""
import argparse
import csv
import sys
import time

import numpy as np
import torch
import torch.nn as nn

import mvrl


def parse_args():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--total-steps", type=int, default=150_000)
    p.add_argument("--num-envs", type=int, default=8)
    p.add_argument("--num-steps", type=int, default=128, help="rollout length per env")
    p.add_argument("--lr", type=float, default=1e-3)
    p.add_argument("--gamma", type=float, default=0.99)
    p.add_argument("--gae-lambda", type=float, default=0.95)
    p.add_argument("--minibatches", type=int, default=4)
    p.add_argument("--epochs", type=int, default=4)
    p.add_argument("--clip", type=float, default=0.2)
    p.add_argument("--ent-coef", type=float, default=0.01)
    p.add_argument("--vf-coef", type=float, default=0.5)
    p.add_argument("--max-grad-norm", type=float, default=0.5)
    p.add_argument("--target", type=float, default=195.0)
    p.add_argument("--threads", type=int, default=1, help="torch threads and env threads")
    p.add_argument("--csv", help="write the learning curve (step, mean return of the last 20 episodes)")
    return p.parse_args()


def layer(n_in, n_out, std=np.sqrt(2)):
    lin = nn.Linear(n_in, n_out)
    nn.init.orthogonal_(lin.weight, std)
    nn.init.constant_(lin.bias, 0.0)
    return lin


class Agent(nn.Module):
    def __init__(self, obs_dim, n_actions):
        super().__init__()
        self.critic = nn.Sequential(layer(obs_dim, 64), nn.Tanh(), layer(64, 64), nn.Tanh(), layer(64, 1, 1.0))
        self.actor = nn.Sequential(layer(obs_dim, 64), nn.Tanh(), layer(64, 64), nn.Tanh(),
                                   layer(64, n_actions, 0.01))

    def value(self, x):
        return self.critic(x).squeeze(-1)

    def act(self, x, action=None):
        dist = torch.distributions.Categorical(logits=self.actor(x))
        if action is None:
            action = dist.sample()
        return action, dist.log_prob(action), dist.entropy(), self.value(x)


def main():
    args = parse_args()
    torch.manual_seed(args.seed)
    torch.set_num_threads(args.threads)
    views = [{"name": "original", "type": "identity"}, {"name": "noisy", "type": "paper_noisy"}]
    envs = mvrl.make_vec("cartpole", num_envs=args.num_envs, threads=args.threads, views=views)
    names = envs.view_names
    as_input = lambda obs: torch.from_numpy(np.concatenate([obs[v] for v in names], axis=1))
    obs_dim = sum(envs.single_observation_space[v].shape[0] for v in names)
    agent = Agent(obs_dim, envs.single_action_space.n)
    optimizer = torch.optim.Adam(agent.parameters(), lr=args.lr, eps=1e-5)

    T, N = args.num_steps, args.num_envs
    batch = T * N
    obs_buf = torch.zeros(T, N, obs_dim)
    act_buf = torch.zeros(T, N, dtype=torch.long)
    logp_buf, rew_buf, done_buf, val_buf = (torch.zeros(T, N) for _ in range(4))

    obs, _ = envs.reset(seed=args.seed)
    next_obs, next_done = as_input(obs), torch.zeros(N)
    returns, curve, step, start = [], [], 0, time.time()
    out = open(args.csv, "w", newline="") if args.csv else None
    writer = csv.writer(out) if out else None
    if writer:
        writer.writerow(["step", "mean_return_last_20"])
    solved = False
    while step < args.total_steps and not solved:
        for t in range(T):
            obs_buf[t], done_buf[t] = next_obs, next_done
            with torch.no_grad():
                action, logp, _, value = agent.act(next_obs)
            act_buf[t], logp_buf[t], val_buf[t] = action, logp, value
            obs, reward, terminated, truncated, info = envs.step(action.numpy())
            rew_buf[t] = torch.from_numpy(reward)
            next_obs = as_input(obs)
            next_done = torch.from_numpy(terminated | truncated).float()
            step += N
            returns.extend(info["episode"]["return"][info["episode"]["ended"]].tolist())
        recent = float(np.mean(returns[-20:])) if returns else 0.0
        if writer:
            writer.writerow([step, f"{recent:.2f}"])
        print(f"step {step:7d}  episodes {len(returns):5d}  mean return (last 20) {recent:6.1f}  "
              f"{step / (time.time() - start):7.0f} steps/s", flush=True)
        if len(returns) >= 20 and recent >= args.target:
            solved = True
            break

        with torch.no_grad():  # GAE
            advantages = torch.zeros(T, N)
            last = torch.zeros(N)
            next_value = agent.value(next_obs)
            for t in reversed(range(T)):
                not_done = 1.0 - (next_done if t == T - 1 else done_buf[t + 1])
                value_next = next_value if t == T - 1 else val_buf[t + 1]
                delta = rew_buf[t] + args.gamma * value_next * not_done - val_buf[t]
                last = delta + args.gamma * args.gae_lambda * not_done * last
                advantages[t] = last
            targets = advantages + val_buf

        b_obs, b_act, b_logp = obs_buf.reshape(batch, -1), act_buf.reshape(-1), logp_buf.reshape(-1)
        b_adv, b_ret = advantages.reshape(-1), targets.reshape(-1)
        size = batch // args.minibatches
        for _ in range(args.epochs):
            for idx in torch.randperm(batch).split(size):
                _, logp, entropy, value = agent.act(b_obs[idx], b_act[idx])
                ratio = (logp - b_logp[idx]).exp()
                adv = b_adv[idx]
                adv = (adv - adv.mean()) / (adv.std() + 1e-8)
                pg = torch.max(-adv * ratio, -adv * ratio.clamp(1 - args.clip, 1 + args.clip)).mean()
                loss = pg - args.ent_coef * entropy.mean() + args.vf_coef * 0.5 * ((value - b_ret[idx]) ** 2).mean()
                optimizer.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(agent.parameters(), args.max_grad_norm)
                optimizer.step()
    if out:
        out.close()
    wall = time.time() - start
    print(f"{'solved' if solved else 'not solved'}: mean return {np.mean(returns[-20:]):.1f} over the last 20 "
          f"episodes after {step} steps ({wall:.1f} s)")
    return 0 if solved else 1


if __name__ == "__main__":
    sys.exit(main())
