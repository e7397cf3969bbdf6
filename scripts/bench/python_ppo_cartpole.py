#!/usr/bin/python3
"""A lean PPO in plain Python PyTorch on CartPole-v1: the peer of
scripts/bench/ppo_cartpole_python.sh. Nothing of mvrl is imported.

CleanRL's ppo.py configuration (what experiments/configs/cartpole_ppo_small.json
sets for mvrl): 4 envs x 128 steps, 4 epochs x 4 minibatches of 128, separate
64-64 tanh actor and critic with orthogonal init, Adam 2.5e-4 (eps 1e-5)
annealed to 0, gamma 0.99, lambda 0.95, clip 0.2 (value loss clipped too),
entropy 0.01, value 0.5, gradient norm 0.5, advantages normalised per
minibatch. The envs are CartPole-v1 (Gym's dynamics, 500-step limit) stepped
together in numpy, which is faster than Gym's per-env Python loop: the peer
is given the better env.

    python3 scripts/bench/python_ppo_cartpole.py [--steps 100000] [--seed 0]

Prints one JSON line: interactions, seconds, interactions/s, the mean return
of the last 20 episodes.
"""
import argparse
import json
import time

import numpy as np
import torch
import torch.nn as nn


class CartPoleVec:
    """N CartPole-v1 envs as numpy arrays; auto-reset at episode end."""

    def __init__(self, n, rng):
        self.n, self.rng = n, rng
        self.state = rng.uniform(-0.05, 0.05, (n, 4))
        self.t = np.zeros(n, dtype=np.int64)

    def step(self, action):
        x, x_dot, th, th_dot = self.state.T
        force = np.where(action == 1, 10.0, -10.0)
        cos, sin = np.cos(th), np.sin(th)
        temp = (force + 0.05 * th_dot ** 2 * sin) / 1.1
        th_acc = (9.8 * sin - cos * temp) / (0.5 * (4.0 / 3.0 - 0.1 * cos ** 2 / 1.1))
        x_acc = temp - 0.05 * th_acc * cos / 1.1
        self.state = np.stack([x + 0.02 * x_dot, x_dot + 0.02 * x_acc, th + 0.02 * th_dot, th_dot + 0.02 * th_acc], 1)
        self.t += 1
        x, th = self.state[:, 0], self.state[:, 2]
        term = (np.abs(x) > 2.4) | (np.abs(th) > 12 * 2 * np.pi / 360)
        trunc = self.t >= 500
        done = term | trunc
        if done.any():
            self.state[done] = self.rng.uniform(-0.05, 0.05, (int(done.sum()), 4))
            self.t[done] = 0
        return self.state.astype(np.float32), np.ones(self.n, dtype=np.float32), term, done


def linear(n_in, n_out, std=np.sqrt(2)):
    layer = nn.Linear(n_in, n_out)
    nn.init.orthogonal_(layer.weight, std)
    nn.init.zeros_(layer.bias)
    return layer


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--steps", type=int, default=100_000)
    p.add_argument("--seed", type=int, default=0)
    a = p.parse_args()
    torch.set_num_threads(1)
    torch.manual_seed(a.seed)
    rng = np.random.default_rng(a.seed)
    N, T, epochs, minibatches = 4, 128, 4, 4
    gamma, lam, clip, ent, vf, max_norm, lr = 0.99, 0.95, 0.2, 0.01, 0.5, 0.5, 2.5e-4
    critic = nn.Sequential(linear(4, 64), nn.Tanh(), linear(64, 64), nn.Tanh(), linear(64, 1, 1.0))
    actor = nn.Sequential(linear(4, 64), nn.Tanh(), linear(64, 64), nn.Tanh(), linear(64, 2, 0.01))
    params = list(critic.parameters()) + list(actor.parameters())
    opt = torch.optim.Adam(params, lr=lr, eps=1e-5)
    env = CartPoleVec(N, rng)
    obs = torch.from_numpy(env.state.astype(np.float32))
    iterations = a.steps // (N * T)
    ep_ret, returns = np.zeros(N), []
    buf_obs = torch.zeros(T, N, 4)
    buf_act, buf_logp, buf_val = torch.zeros(T, N, dtype=torch.long), torch.zeros(T, N), torch.zeros(T, N)
    buf_rew, buf_term, buf_done = torch.zeros(T, N), torch.zeros(T, N), torch.zeros(T, N)
    start = time.perf_counter()
    for it in range(iterations):
        for g in opt.param_groups:
            g["lr"] = lr * (1.0 - it / iterations)
        with torch.no_grad():
            for t in range(T):
                dist = torch.distributions.Categorical(logits=actor(obs))
                act = dist.sample()
                buf_obs[t], buf_act[t], buf_logp[t] = obs, act, dist.log_prob(act)
                buf_val[t] = critic(obs).squeeze(-1)
                o, r, term, done = env.step(act.numpy())
                ep_ret += r
                for i in np.nonzero(done)[0]:
                    returns.append(ep_ret[i])
                    ep_ret[i] = 0
                buf_rew[t], buf_term[t], buf_done[t] = torch.from_numpy(r), torch.from_numpy(term.astype(np.float32)), \
                    torch.from_numpy(done.astype(np.float32))
                obs = torch.from_numpy(o)
            # GAE; a truncated step bootstraps from the next row's value (as CleanRL does).
            next_val = critic(obs).squeeze(-1)
            adv = torch.zeros(T, N)
            last = torch.zeros(N)
            for t in reversed(range(T)):
                nv = next_val if t == T - 1 else buf_val[t + 1]
                delta = buf_rew[t] + gamma * nv * (1 - buf_term[t]) - buf_val[t]
                last = delta + gamma * lam * (1 - buf_done[t]) * last
                adv[t] = last
            ret = adv + buf_val
        b_obs, b_act, b_logp = buf_obs.reshape(-1, 4), buf_act.reshape(-1), buf_logp.reshape(-1)
        b_adv, b_ret, b_val = adv.reshape(-1), ret.reshape(-1), buf_val.reshape(-1)
        size = N * T // minibatches
        for _ in range(epochs):
            perm = torch.randperm(N * T)
            for k in range(minibatches):
                mb = perm[k * size:(k + 1) * size]
                dist = torch.distributions.Categorical(logits=actor(b_obs[mb]))
                logp = dist.log_prob(b_act[mb])
                ratio = (logp - b_logp[mb]).exp()
                mb_adv = (b_adv[mb] - b_adv[mb].mean()) / (b_adv[mb].std() + 1e-8)
                pg = torch.max(-mb_adv * ratio, -mb_adv * ratio.clamp(1 - clip, 1 + clip)).mean()
                v = critic(b_obs[mb]).squeeze(-1)
                v_clipped = b_val[mb] + (v - b_val[mb]).clamp(-clip, clip)
                v_loss = 0.5 * torch.max((v - b_ret[mb]) ** 2, (v_clipped - b_ret[mb]) ** 2).mean()
                loss = pg - ent * dist.entropy().mean() + vf * v_loss
                opt.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(params, max_norm)
                opt.step()
    seconds = time.perf_counter() - start
    steps = iterations * N * T
    print(json.dumps({"interactions": steps, "seconds": round(seconds, 3),
                      "interactions_per_s": round(steps / seconds),
                      "last_20_episodes_return": round(float(np.mean(returns[-20:])), 1) if returns else None}))


if __name__ == "__main__":
    main()
