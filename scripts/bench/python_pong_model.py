#!/usr/bin/python3
"""A lean plain-PyTorch reference of mvrl's multi-view Pong model benchmark
(build/bin/mvrl_pong_model experiments/configs/pong_model_benchmark.json,
benchmark.minibatches > 0; run_benchmark in
algorithms/multi_view_model/pong_model.cpp): the same model, the same two
minibatch updates and the same GFLOP formula, for a side-by-side comparison
(issue 23). Nothing of mvrl is imported.

Mirrored from the C++:
  * model (make_model): two ConvVAEs (models/conv_vae.cpp; World Models
    layers: 4 stride-2 k4 convs 32/64/128/256 + ReLU, linear mu and logvar
    1024 -> K, log_std = logvar / 2; decoder linear K -> 1024 as 1024x1x1,
    stride-2 transposed convs 128 k5, 64 k5, 32 k6 (ReLU), 1 k6 -> logits),
    each encoder seeing frame - the view's mean pixel; one memory
    (models/latent_memory.cpp): LSTM over [s, one_hot(a)] (6 actions), hidden
    32, Gaussian head (linear mean and linear log-std, orthogonal gain 1,
    log-std clamped to [-20, 2]);
  * prediction minibatch (MultiViewLearner::prediction_update, pixel-form
    L_p): per view, encode all B (L+1) frames, sample s_0..s_{L-1}, run the
    memory over them and the actions, sample s_hat_1..s_hat_L, decode them,
    Bernoulli NLL against frames 1..L + KL(pred || N(0, I)) floored at
    free_bits_per_dim * K; one backward of the sum over views; the memory's
    Adam (gradient values clipped to [-1, 1], lr decayed after the step) and
    the views' Adam both step;
  * reconstruction minibatch (reconstruction_update): the frozen reference
    (a copy of view 0's VAE made at the start) encodes view 0's frames without
    gradients; per view, encode, sample, decode all frames, Bernoulli NLL +
    floored KL, view 1 also + alignment_weight * L_H (batch means of mu and
    logvar against the reference, alpha 1, beta 0.1); the views' Adam steps;
  * sizes and learner settings read from the config (batch 16, length 25,
    K 32, memory_hidden 32, 2 views original + transposed, 2 threads);
  * FLOPs: conv_vae_macs / pred_flop / rec_flop of run_benchmark, computed
    on this model; the first minibatch of each kind is a warm-up.

What differs:
  * the decoder uses torch.nn.ConvTranspose2d as it is (PyTorch 1.13's CPU
    slow_conv_transpose2d); mvrl computes the same stride-2 transposed
    convolutions as an ordinary convolution + pixel shuffle (conv_vae.cpp).
    Parameter shapes (and so the parameter count) are the same;
  * the data are synthetic: sparse binary 64x64 frames (Pong's preprocessed
    view is [1, 64, 64] in [0, 1], mostly 0) and uniform random actions;
    view 1 is view 0 transposed (corresponding windows). mvrl samples windows
    from a collected dataset; data preparation is not timed in either;
  * no gradient-norm bookkeeping (mvrl computes both parts' norms for its
    stats), no non-finite checks, no mallopt tuning: what a PyTorch user
    would write. Gradients are cleared with zero_grad(set_to_none=True),
    which is what mvrl's clear_gradients does.

    /usr/bin/python3 scripts/bench/python_pong_model.py [--threads 2] [--minibatches 2]

(/usr/bin/python3: Debian's python3-torch.) Prints one JSON line.
"""
import argparse
import copy
import json
import os
import resource
import sys
import time

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

HERE = os.path.dirname(os.path.abspath(__file__))
DEFAULT_CONFIG = os.path.join(HERE, "..", "..", "experiments", "configs", "pong_model_benchmark.json")
NUM_ACTIONS = 6  # envs/pong/game.h kNumActions


class ConvVAE(nn.Module):
    """models/conv_vae.cpp, registered in the same order (the FLOP walk relies on it)."""

    def __init__(self, channels=1, latent_dim=32):
        super().__init__()
        conv = lambda i, o: nn.Conv2d(i, o, 4, stride=2)
        deconv = lambda i, o, k: nn.ConvTranspose2d(i, o, k, stride=2)
        # 64 -> 31 -> 14 -> 6 -> 2 pixels per side.
        self.encoder = nn.Sequential(conv(channels, 32), nn.ReLU(), conv(32, 64), nn.ReLU(), conv(64, 128),
                                     nn.ReLU(), conv(128, 256), nn.ReLU(), nn.Flatten())
        self.mu = nn.Linear(1024, latent_dim)
        self.logvar = nn.Linear(1024, latent_dim)
        self.decoder_input = nn.Linear(latent_dim, 1024)
        # 1 -> 5 -> 13 -> 30 -> 64 pixels per side.
        self.decoder = nn.Sequential(deconv(1024, 128, 5), nn.ReLU(), deconv(128, 64, 5), nn.ReLU(),
                                     deconv(64, 32, 6), nn.ReLU(), deconv(32, channels, 6))
        self.register_buffer("input_offset", torch.zeros(1, channels, 1, 1))

    def encode(self, obs):  # [N, C, 64, 64] -> (mean, log_std) [N, K]
        h = self.encoder(obs - self.input_offset)
        return self.mu(h), 0.5 * self.logvar(h)

    def decode(self, z):  # [N, K] -> logits [N, C, 64, 64]
        return self.decoder(self.decoder_input(z).view(z.size(0), 1024, 1, 1))


class LatentMemory(nn.Module):
    """models/latent_memory.cpp: LSTM over [s, one_hot(a)], Gaussian head with state-dependent std."""

    def __init__(self, latent_dim, num_actions, hidden):
        super().__init__()
        self.num_actions = num_actions
        self.lstm = nn.LSTM(latent_dim + num_actions, hidden, batch_first=True)
        self.mean = nn.Linear(hidden, latent_dim)
        self.log_std_layer = nn.Linear(hidden, latent_dim)
        for layer in (self.mean, self.log_std_layer):  # init_linear(gain 1.0), log-std bias init 0
            nn.init.orthogonal_(layer.weight, 1.0)
            nn.init.zeros_(layer.bias)

    def forward(self, z, actions):  # [B, T, K], int64 [B, T] -> (mean, log_std) [B, T, K]; zero initial state
        x = torch.cat([z, F.one_hot(actions, self.num_actions).to(z.dtype)], -1)
        out, _ = self.lstm(x)
        return self.mean(out), self.log_std_layer(out).clamp(-20.0, 2.0)


class MultiViewModel(nn.Module):
    def __init__(self, views, latent_dim, memory_hidden, num_actions):
        super().__init__()
        self.views = nn.ModuleList([ConvVAE(1, latent_dim) for _ in range(views)])
        self.memory = LatentMemory(latent_dim, num_actions, memory_hidden)


def rsample(mean, log_std):
    return mean + log_std.exp() * torch.randn_like(mean)


def kl_std_normal(mean, log_std):  # KL(q || N(0, I)) summed over the last dim
    return (0.5 * (mean * mean + torch.exp(2 * log_std) - 1.0) - log_std).sum(-1)


def bernoulli_nll(logits, x):  # -log p(x | logits) per sample, averaged over samples
    return F.binary_cross_entropy_with_logits(logits, x, reduction="none").reshape(x.size(0), -1).sum(1).mean()


class Learner:
    """MultiViewLearner's prediction_update and reconstruction_update (objective "authors")."""

    def __init__(self, model, o):
        self.model, self.o = model, o
        self.memory_params = list(model.memory.parameters())
        self.view_params = list(model.views.parameters())
        self.memory_lr = o["memory_lr"]
        self.memory_adam = torch.optim.Adam(self.memory_params, lr=self.memory_lr)
        self.view_adam = torch.optim.Adam(self.view_params, lr=o["view_lr"])
        self.reference = copy.deepcopy(model.views[0]).eval()
        for p in self.reference.parameters():
            p.requires_grad_(False)
        self.floor = o["free_bits_per_dim"] * o["latent_dim"]

    def prediction_update(self, frames, actions):
        m, k, total, stats = self.model, self.o["latent_dim"], 0, {}
        for v, vae in enumerate(m.views):
            f = frames[v]  # [B, L+1, 1, 64, 64]
            b, t = f.shape[:2]
            mean, log_std = vae.encode(f.reshape(b * t, *f.shape[2:]))
            mean, log_std = mean.view(b, t, k), log_std.reshape(b, t, k)
            s = rsample(mean[:, :-1], log_std[:, :-1])
            p_mean, p_log_std = m.memory(s, actions[v])  # predictions of s_1..s_L
            s_hat = rsample(p_mean, p_log_std).reshape(-1, k)
            nxt = f[:, 1:].reshape(-1, *f.shape[2:])
            if self.o["pixel"]:
                nll = bernoulli_nll(vae.decode(s_hat), nxt)
                kl = kl_std_normal(p_mean.reshape(-1, k), p_log_std.reshape(-1, k)).clamp_min(self.floor).mean()
                loss = nll + kl
            else:  # latent form (not the benchmark's setting)
                loss = ((p_mean - mean[:, 1:].detach()) ** 2).sum(-1).mean()
            stats["L_p/%d" % v] = loss.item()
            total = total + loss
        self.memory_adam.zero_grad(set_to_none=True)
        self.view_adam.zero_grad(set_to_none=True)
        total.backward()
        if self.o["memory_clip_value"] > 0:
            nn.utils.clip_grad_value_(self.memory_params, self.o["memory_clip_value"])
        self.memory_adam.step()
        self.view_adam.step()
        o = self.o
        self.memory_lr = (self.memory_lr - o["memory_lr_min"]) * o["memory_lr_decay"] + o["memory_lr_min"]
        for g in self.memory_adam.param_groups:
            g["lr"] = self.memory_lr
        return stats

    def reconstruction_update(self, frames):
        flat = [f.reshape(-1, *f.shape[2:]) for f in frames]
        with torch.no_grad():
            ref_mean, ref_log_std = self.reference.encode(flat[0])
        total, stats = 0, {}
        for v, vae in enumerate(self.model.views):
            x = flat[v]
            mean, log_std = vae.encode(x)
            nll = bernoulli_nll(vae.decode(rsample(mean, log_std)), x)
            kl = kl_std_normal(mean, log_std).clamp_min(self.floor).mean()
            loss = nll + kl
            stats["L_r/%d" % v] = loss.item()
            if v > 0:  # L_H: batch means of mu and logvar against the frozen reference
                mu_gap = mean.mean(0) - ref_mean.mean(0)
                logvar_gap = 2.0 * (log_std.mean(0) - ref_log_std.mean(0))
                h = self.o["alignment_alpha"] * (mu_gap ** 2).sum() + self.o["alignment_beta"] * (logvar_gap ** 2).sum()
                loss = loss + self.o["alignment_weight"] * h
            total = total + loss
        self.view_adam.zero_grad(set_to_none=True)
        total.backward()
        self.view_adam.step()
        return stats


def conv_vae_macs(vae, decoder):
    """run_benchmark's conv_vae_macs: modules whose name starts with "decoder" (decoder_input too) count as decoder."""
    macs, size = 0, (1 if decoder else 64)
    for name, mod in vae.named_modules():
        if not name or name.startswith("decoder") != decoder:
            continue
        if isinstance(mod, nn.Conv2d):
            k, s = mod.kernel_size[0], mod.stride[0]
            size = (size - k) // s + 1
            macs += size * size * mod.out_channels * mod.in_channels * k * k
        elif isinstance(mod, nn.ConvTranspose2d):
            k, s = mod.kernel_size[0], mod.stride[0]
            macs += size * size * mod.out_channels * mod.in_channels * k * k
            size = (size - 1) * s + k
        elif isinstance(mod, nn.Linear):
            macs += mod.in_features * mod.out_features
    return macs


def sgemm_gflop_per_s(n=1024):
    """The same yardstick as mvrl's benchmark: best of 5 x 4 float n x n matrix products."""
    with torch.no_grad():
        a, b = torch.randn(n, n), torch.randn(n, n)
        c = torch.mm(a, b)
        best = 0.0
        for _ in range(5):
            t = time.perf_counter()
            for _ in range(4):
                torch.mm(a, b, out=c)
            best = max(best, 4 * 2.0 * n ** 3 / (time.perf_counter() - t) / 1e9)
    return best


def transform(frames, name):
    """envs/views/image_views.h on [..., H, W] frames in [0, 1]."""
    if name == "original":
        return frames
    if name == "transposed":
        return frames.transpose(-1, -2).contiguous()
    if name == "hswapped":
        return torch.roll(frames, -frames.size(-1) // 2, -1)
    if name == "inverse":
        return 1.0 - frames
    if name == "mirror":
        return frames.flip(-1)
    raise ValueError("unknown view " + name)


def synthetic_batch(views, batch, length, gen):
    """Sparse binary [B, L+1, 1, 64, 64] frames (about 3% ones) and uniform actions [B, L], corresponding views."""
    f0 = (torch.rand(batch, length + 1, 1, 64, 64, generator=gen) < 0.03).float()
    actions = torch.randint(0, NUM_ACTIONS, (batch, length), generator=gen)
    return [transform(f0, v) for v in views], [actions for _ in views]


def read_options(path):
    cfg = {}
    if path and os.path.exists(path):
        with open(path) as f:
            cfg = json.load(f)
    model, learner = cfg.get("model", {}), cfg.get("learner", {})
    o = {
        "latent_dim": model.get("latent_dim", 32),
        "memory_hidden": model.get("memory_hidden", 32),
        "center_inputs": model.get("center_inputs", True),
        "batch": learner.get("batch", 16),
        "length": learner.get("length", 25),
        "memory_lr": learner.get("memory_lr", 1e-3),
        "memory_lr_min": learner.get("memory_lr_min", 1e-5),
        "memory_lr_decay": learner.get("memory_lr_decay", 0.99999),
        "memory_clip_value": learner.get("memory_clip_value", 1.0),
        "view_lr": learner.get("view_lr", 1e-4),
        "alignment_weight": learner.get("alignment_weight", 0.5),
        "alignment_alpha": learner.get("alignment_alpha", 1.0),
        "alignment_beta": learner.get("alignment_beta", 0.1),
        "free_bits_per_dim": learner.get("free_bits_per_dim", 0.5),
        "pixel": learner.get("prediction_loss", "latent") == "pixel",
        "prediction_minibatches": learner.get("prediction_minibatches", 20),
        "reconstruction_minibatches": learner.get("reconstruction_minibatches", 10),
        "views": ["original", cfg.get("partners", ["transposed"])[0]],
        "seed": cfg.get("seed", 0),
    }
    for key in ("view_clip_norm", "open_loop_horizon", "align_view0", "objective", "alignment_means"):
        if key in learner:
            raise SystemExit("learner.%s: not mirrored by this reference" % key)
    return o, cfg.get("threads", 2)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--config", default=DEFAULT_CONFIG, help="an mvrl pong_model config (sizes, learner settings)")
    ap.add_argument("--threads", type=int, default=None, help="torch.set_num_threads (default: the config's, 2)")
    ap.add_argument("--minibatches", type=int, default=2, help="timed minibatches of each kind, after 1 warm-up")
    args = ap.parse_args()
    o, cfg_threads = read_options(args.config)
    threads = args.threads if args.threads is not None else cfg_threads
    torch.set_num_threads(threads)
    torch.manual_seed(o["seed"])
    gen = torch.Generator().manual_seed(o["seed"] + 1)

    model = MultiViewModel(len(o["views"]), o["latent_dim"], o["memory_hidden"], NUM_ACTIONS)
    if o["center_inputs"]:  # center_inputs(): each view's mean pixel over 64 windows
        frames, _ = synthetic_batch(o["views"], 64, o["length"], gen)
        with torch.no_grad():
            for vae, f in zip(model.views, frames):
                vae.input_offset.copy_(f.transpose(0, 2).reshape(f.size(2), -1).mean(1).view(1, -1, 1, 1))
    learner = Learner(model, o)  # the reference is copied after the offsets are set, as in mvrl

    enc = 2.0 * conv_vae_macs(model.views[0], False)
    dec = 2.0 * conv_vae_macs(model.views[0], True)
    frames_n = o["batch"] * (o["length"] + 1)
    targets = o["batch"] * o["length"]
    pred_flop = 2 * 3 * (frames_n * enc + (targets * dec if o["pixel"] else 0.0))
    rec_flop = 2 * 3 * frames_n * (enc + dec) + frames_n * enc

    sgemm_before = sgemm_gflop_per_s()
    pred_s, rec_s = [], []
    for i in range(args.minibatches + 1):  # the first of each is a warm-up
        frames, actions = synthetic_batch(o["views"], o["batch"], o["length"], gen)
        t = time.perf_counter()
        learner.prediction_update(frames, actions)
        p = time.perf_counter() - t
        t = time.perf_counter()
        learner.reconstruction_update(frames)
        r = time.perf_counter() - t
        if i > 0:
            pred_s.append(p)
            rec_s.append(r)
        print("minibatch %d: prediction %.3f s, reconstruction %.3f s%s" % (i, p, r, " (warm-up)" if i == 0 else ""),
              file=sys.stderr)
    sgemm_after = sgemm_gflop_per_s()
    sgemm = 0.5 * (sgemm_before + sgemm_after)
    p, r = float(np.mean(pred_s)), float(np.mean(rec_s))
    print(json.dumps({
        "program": "python_pong_model.py",
        "torch_version": torch.__version__,
        "threads": threads,
        "pair": "-".join(o["views"]),
        "parameters": sum(q.numel() for q in model.parameters() if q.requires_grad),
        "batch": o["batch"],
        "frames_per_sequence": o["length"] + 1,
        "prediction_loss": "pixel" if o["pixel"] else "latent",
        "encoder_forward_gflop_per_frame": enc / 1e9,
        "decoder_forward_gflop_per_frame": dec / 1e9,
        "prediction_minibatch_gflop": pred_flop / 1e9,
        "reconstruction_minibatch_gflop": rec_flop / 1e9,
        "prediction_minibatch_s": p,
        "reconstruction_minibatch_s": r,
        "prediction_gflop_per_s": pred_flop / 1e9 / p,
        "reconstruction_gflop_per_s": rec_flop / 1e9 / r,
        "prediction_minibatch_s_each": pred_s,
        "reconstruction_minibatch_s_each": rec_s,
        "sgemm_1024_gflop_per_s_before": sgemm_before,
        "sgemm_1024_gflop_per_s_after": sgemm_after,
        "prediction_share_of_sgemm": pred_flop / 1e9 / p / sgemm,
        "reconstruction_share_of_sgemm": rec_flop / 1e9 / r / sgemm,
        "iteration_s_estimate": o["prediction_minibatches"] * p + o["reconstruction_minibatches"] * r,
        "peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
        "minibatches_timed": len(pred_s),
    }))


if __name__ == "__main__":
    main()
