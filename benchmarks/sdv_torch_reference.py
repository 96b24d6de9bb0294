#!/usr/bin/env python3
"""An independent PyTorch run of SDV with the authors' code's semantics, for issue 14.

Why: on the D4RL-level hopper-medium file sdv scores 40.9 (the paper: 97.0) while TD3+BC and BC
reach their D4RL figures there. Every formula of the library has been checked against the paper
and the authors' code piece by piece; this script checks the whole: the same algorithm written a
second time, in PyTorch, the way the authors' code (Misakau/SDV, read, not copied) runs it, on the
same file, scored with the same simulator (sdv's Python module). If it scores as sdv does, the
library's SDV is faithful end to end and the gap lies outside the implementation; if it scores
far higher, sdv has a fault the piecewise checks missed.

What it does, as the authors' main.py / sdv.py / algo/{sac,mbpo}.py do (each point as in
shared/specs/sdv-algorithm.md):
  data      D4RL's qlearning_dataset rule (timeout transitions dropped), rewards * 1000 /
            (max - min episode return), observations and next observations standardised with the
            observations' mean and std + 1e-3, in place: everything downstream sees them so.
  phase 1   --model-steps fixed steps (no early stopping, no holdout: the authors' way), batch 256
            drawn with replacement; per step V (twin, expectile 0.7 on the min), Q (twin, the mean
            of both heads' MSE to r + gamma (1-d) V(s')), Q's target by 0.005, then g (s -> s',
            2x256 ReLU) and T ([s,a] -> [s', r], 3x256 Swish), each a Gaussian with one
            state-independent log-std clamped to [-5, 2], weighted by min(exp(alpha A), 100), with
            next V, V and target Q taken before this step's updates. alpha = 0 (SDV-b) trains g
            and T by plain MLE and no values.
  phase 2   SAC (actor 2x256 ReLU with mean and log-std heads, log-std clamped to [-20, 2], tanh
            squashing with the log(1 - tanh^2 + eps) correction; twin critics 2x256; lr 3e-4;
            automatic temperature, target -|A|, log alpha from 0; gamma 0.99, tau 0.005; critics,
            then actor, then temperature), every 1000 steps a rollout of 50 000 data states for k
            steps (actions sampled; s' and r sampled from T; r clipped to the data's range; the
            penalty lambda * ||mean_g(s) - s'|| in normalised units; the hopper's termination on
            de-normalised states, both bounds checked), into a FIFO model buffer of 1e6;
            minibatches of 256 with int(256 f) from the data. Evaluation every epoch: 10 episodes,
            action tanh(mean) of the normalised observation, D4RL normalised score.

Usage:
  PYTHONPATH=build/python /usr/bin/python3 benchmarks/sdv_torch_reference.py \\
      --data /work/runs/datasets-native-seed1/hopper-medium.hdf5 --out /work/runs/torch-ref/s0 --seed 0
Checkpoints every --checkpoint-every epochs (and every 50 000 phase-1 steps) into --out, and on
SIGINT / SIGTERM at the next epoch end or phase-1 log row; run the
same command again to resume. Needs python3-torch (Debian) and sdv's Python module (for the
dataset and the simulator). Not part of the test suite: a measurement tool.
"""

import argparse
import csv
import json
import os
import signal
import sys
import time


def parse_args(argv):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter,
                                epilog="See the module docstring for what is reproduced.")
    p.add_argument("--data", required=True, help="D4RL-layout HDF5 file (hopper, walker2d or halfcheetah)")
    p.add_argument("--out", required=True, help="run directory (checkpoints, logs, report.json)")
    p.add_argument("--env", default=None, help="simulator name for sdv.Env (default: the dataset's env)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--alpha", type=float, default=10.0, help="advantage weighting (0: SDV-b)")
    p.add_argument("--lam", type=float, default=5.0, help="penalty coefficient lambda (Table 4 hopper-medium: 5)")
    p.add_argument("--real-ratio", type=float, default=0.1, help="f, the data's share of each minibatch")
    p.add_argument("--horizon", type=int, default=1, help="rollout length k")
    p.add_argument("--model-steps", type=int, default=500000, help="phase-1 steps (the authors': 500000)")
    p.add_argument("--fit", default=None,
                   help="skip phase 1: T and g from an sdv fit, exported by results/mujoco-hopper-torch-reference/"
                        "src/export_fit.cpp (phase 2 from the very models sdv's phase 2 used)")
    p.add_argument("--epochs", type=int, default=1000)
    p.add_argument("--steps-per-epoch", type=int, default=1000)
    p.add_argument("--rollout-batch", type=int, default=50000)
    p.add_argument("--eval-episodes", type=int, default=10)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--checkpoint-every", type=int, default=10, help="epochs between checkpoints")
    p.add_argument("--stop-after-minutes", type=float, default=0,
                   help="checkpoint and exit cleanly after this long (0: run to the end)")
    a = p.parse_args(argv)
    if not 0 <= a.real_ratio <= 1:
        p.error(f"--real-ratio must lie in [0, 1], got {a.real_ratio}")
    for name in ("horizon", "epochs", "steps_per_epoch", "rollout_batch", "eval_episodes", "threads"):
        if getattr(a, name) < 1:
            p.error(f"--{name.replace('_', '-')} must be >= 1, got {getattr(a, name)}")
    if a.model_steps < 0:
        p.error(f"--model-steps must be >= 0, got {a.model_steps}")
    if a.fit and not os.path.isfile(a.fit):
        p.error(f"--fit: no such file: {a.fit}")
    if not os.path.isfile(a.data):
        p.error(f"--data: no such file: {a.data}")
    return a


ARGS = parse_args(sys.argv[1:])

import numpy as np  # noqa: E402
import torch  # noqa: E402
import torch.nn as nn  # noqa: E402

try:
    import sdv  # noqa: E402
except ImportError as e:
    sys.exit(f"sdv_torch_reference: sdv's Python module is not importable ({e}); set PYTHONPATH=build/python")

torch.set_num_threads(ARGS.threads)
F32_EPS = float(np.finfo(np.float32).eps)


# ---------------------------------------------------------------------------------------------
# data

def load_data(path):
    d = sdv.load_d4rl(path)
    obs = np.asarray(d.observations, dtype=np.float32)
    nxt = np.asarray(d.next_observations, dtype=np.float32)
    act = np.asarray(d.actions, dtype=np.float32)
    rew = np.asarray(d.rewards, dtype=np.float32).reshape(-1)
    term = np.asarray(d.terminals, dtype=np.float32).reshape(-1)
    tout = np.asarray(d.timeouts).reshape(-1).astype(bool)
    if obs.shape[0] != act.shape[0] and obs.shape[1] == act.shape[0]:  # column-major from sdv
        obs, nxt, act = obs.T, nxt.T, act.T
    obs, nxt, act = (np.ascontiguousarray(x) for x in (obs, nxt, act))
    returns = np.asarray(d.episode_returns(), dtype=np.float64)
    scale = 1000.0 / (returns.max() - returns.min())
    keep = ~tout  # qlearning_dataset skips the transitions that end by the time limit
    env_name = ARGS.env or str(d.metadata.get("env", ""))
    if not env_name:
        sys.exit(f"sdv_torch_reference: {path} names no environment in its metadata; pass --env")
    return dict(obs=obs[keep], next_obs=nxt[keep], act=act[keep], rew=rew[keep] * scale,
                term=term[keep], scale=scale, env=env_name, n_dropped=int(tout.sum()))


def termination(env, raw_next):
    """Which imagined transitions end an episode, on de-normalised next states (numpy, bool)."""
    finite = np.isfinite(raw_next).all(axis=1)
    if env == "hopper":
        h, ang = raw_next[:, 0], raw_next[:, 1]
        alive = finite & (np.abs(raw_next[:, 1:]) < 100).all(axis=1) & (h > 0.7) & (np.abs(ang) < 0.2)
    elif env == "walker2d":
        h, ang = raw_next[:, 0], raw_next[:, 1]
        alive = finite & (h > 0.8) & (h < 2.0) & (ang > -1.0) & (ang < 1.0)
    else:
        alive = finite
    return ~alive


# ---------------------------------------------------------------------------------------------
# networks

class Swish(nn.Module):
    def forward(self, x):
        return x * torch.sigmoid(x)


def mlp(sizes, act=nn.ReLU, last_act=False):
    layers = []
    for i in range(len(sizes) - 1):
        layers.append(nn.Linear(sizes[i], sizes[i + 1]))
        if i < len(sizes) - 2 or last_act:
            layers.append(act())
    return nn.Sequential(*layers)


class Twin(nn.Module):
    """Two value heads; forward is their minimum."""

    def __init__(self, inp):
        super().__init__()
        self.h1 = mlp([inp, 256, 256, 256, 1])
        self.h2 = mlp([inp, 256, 256, 256, 1])

    def both(self, x):
        return self.h1(x).squeeze(-1), self.h2(x).squeeze(-1)

    def forward(self, x):
        return torch.min(*self.both(x))


class Gaussian(nn.Module):
    """Mean from an MLP, one state-independent log-std clamped to [-5, 2]."""

    def __init__(self, inp, out, hidden, act):
        super().__init__()
        self.net = mlp([inp] + [256] * hidden + [out], act)
        self.log_std = nn.Parameter(torch.zeros(out))

    def std(self):
        return self.log_std.clamp(-5.0, 2.0).exp()

    def log_prob(self, x, y):
        return torch.distributions.Normal(self.net(x), self.std()).log_prob(y).sum(-1)


class Actor(nn.Module):
    def __init__(self, obs_dim, act_dim):
        super().__init__()
        self.body = mlp([obs_dim, 256, 256], last_act=True)
        self.mu = nn.Linear(256, act_dim)
        self.sigma = nn.Linear(256, act_dim)

    def forward(self, obs, deterministic=False):
        h = self.body(obs)
        mu = self.mu(h)
        if deterministic:
            return torch.tanh(mu), None
        std = self.sigma(h).clamp(-20.0, 2.0).exp()
        dist = torch.distributions.Normal(mu, std)
        u = dist.rsample()
        a = torch.tanh(u)
        logp = dist.log_prob(u).sum(-1) - torch.log(1.0 * (1 - a.pow(2)) + F32_EPS).sum(-1)
        return a, logp


def critic(obs_dim, act_dim):
    return mlp([obs_dim + act_dim, 256, 256, 1])


# ---------------------------------------------------------------------------------------------
# the run

class Run:
    def __init__(self, a, data):
        self.a = a
        self.env_name = data["env"]
        self.O = data["obs"].shape[1]
        self.A = data["act"].shape[1]
        obs64 = data["obs"].astype(np.float64)  # float32 sums over a strided axis lose digits
        self.mean = obs64.mean(0).astype(np.float32)
        self.std = (obs64.std(0) + 1e-3).astype(np.float32)
        norm = lambda x: ((x - self.mean) / self.std).astype(np.float32)  # noqa: E731
        self.D = {k: torch.from_numpy(v) for k, v in dict(
            obs=norm(data["obs"]), next_obs=norm(data["next_obs"]), act=data["act"],
            rew=data["rew"].astype(np.float32), term=data["term"]).items()}
        self.N = self.D["obs"].shape[0]
        self.r_min = float(self.D["rew"].min())
        self.r_max = float(self.D["rew"].max())
        O, A = self.O, self.A
        self.v, self.q = Twin(O), Twin(O + A)
        self.q_target = Twin(O + A)
        self.q_target.load_state_dict(self.q.state_dict())
        self.g = Gaussian(O, O, 2, nn.ReLU)
        self.T = Gaussian(O + A, O + 1, 3, Swish)
        self.opt_v = torch.optim.Adam(self.v.parameters(), lr=1e-4)
        self.opt_q = torch.optim.Adam(self.q.parameters(), lr=1e-4)
        self.opt_g = torch.optim.Adam(self.g.parameters(), lr=1e-4)
        self.opt_T = torch.optim.Adam(self.T.parameters(), lr=1e-4)
        self.actor = Actor(O, A)
        self.c1, self.c2 = critic(O, A), critic(O, A)
        self.c1_t, self.c2_t = critic(O, A), critic(O, A)
        self.c1_t.load_state_dict(self.c1.state_dict())
        self.c2_t.load_state_dict(self.c2.state_dict())
        self.opt_actor = torch.optim.Adam(self.actor.parameters(), lr=3e-4)
        self.opt_c1 = torch.optim.Adam(self.c1.parameters(), lr=3e-4)
        self.opt_c2 = torch.optim.Adam(self.c2.parameters(), lr=3e-4)
        self.log_alpha = torch.zeros(1, requires_grad=True)
        self.opt_alpha = torch.optim.Adam([self.log_alpha], lr=3e-4)
        self.target_entropy = -float(A)
        cap = 10 ** 6
        self.M = dict(obs=torch.zeros(cap, O), act=torch.zeros(cap, A), rew=torch.zeros(cap),
                      next_obs=torch.zeros(cap, O), term=torch.zeros(cap))
        self.m_ptr, self.m_size, self.m_cap = 0, 0, cap
        self.model_step = 0
        self.epoch = 0
        self.history = []
        self.phase1_log = []

    # -- phase 1 ------------------------------------------------------------------------------
    def batch(self, n):
        i = torch.randint(0, self.N, (n,))
        return {k: v[i] for k, v in self.D.items()}

    def phase1_step(self):
        b = self.batch(256)
        o, a_, r, no, d = b["obs"], b["act"], b["rew"], b["next_obs"], b["term"]
        x = torch.cat([o, a_], 1)
        y = torch.cat([no, r.view(-1, 1)], 1)
        out = {}
        if self.a.alpha != 0:
            with torch.no_grad():
                target_q = self.q_target(x)
                next_v = self.v(no)
            v = self.v(o)
            adv = target_q - v
            v_loss = (torch.abs(0.7 - (adv < 0).float()) * adv ** 2).mean()
            self.opt_v.zero_grad(set_to_none=True)
            v_loss.backward()
            self.opt_v.step()
            targets = r + (1.0 - d) * 0.99 * next_v
            q1, q2 = self.q.both(x)
            q_loss = (((q1 - targets) ** 2).mean() + ((q2 - targets) ** 2).mean()) / 2
            self.opt_q.zero_grad(set_to_none=True)
            q_loss.backward()
            self.opt_q.step()
            with torch.no_grad():
                for t, s in zip(self.q_target.parameters(), self.q.parameters()):
                    t.mul_(1 - 0.005).add_(s, alpha=0.005)
            v = v.detach()
            w_g = torch.exp(self.a.alpha * (targets - v)).clamp(max=100.0)
            w_T = torch.exp(self.a.alpha * (targets - target_q)).clamp(max=100.0)
            out.update(v_mean=float(v.mean()), q_mean=float(q1.mean()),
                       w_g_cap=float((w_g >= 100).float().mean()), w_T_cap=float((w_T >= 100).float().mean()))
        else:
            w_g = w_T = torch.ones(o.shape[0])
        g_loss = (w_g * -self.g.log_prob(o, no)).mean()
        self.opt_g.zero_grad(set_to_none=True)
        g_loss.backward()
        self.opt_g.step()
        T_loss = (w_T * -self.T.log_prob(x, y)).mean()
        self.opt_T.zero_grad(set_to_none=True)
        T_loss.backward()
        self.opt_T.step()
        out.update(g_loss=float(g_loss), T_loss=float(T_loss))
        return out

    @torch.no_grad()
    def model_fit_rms(self, n=20000):
        i = torch.arange(0, self.N, max(1, self.N // n))
        o, a_, r, no = (self.D[k][i] for k in ("obs", "act", "rew", "next_obs"))
        Tm = self.T.net(torch.cat([o, a_], 1))
        gm = self.g.net(o)
        return dict(T_state_rms=float(((Tm[:, :-1] - no) ** 2).mean().sqrt()),
                    T_reward_rms=float(((Tm[:, -1] - r) ** 2).mean().sqrt()),
                    g_rms=float(((gm - no) ** 2).mean().sqrt()),
                    T_std_mean=float(self.T.std().mean()), g_std_mean=float(self.g.std().mean()),
                    dist_data=float((gm - no).norm(dim=1).mean()))

    # -- phase 2 ------------------------------------------------------------------------------
    @torch.no_grad()
    def rollout(self):
        i = torch.randint(0, self.N, (self.a.rollout_batch,))
        o = self.D["obs"][i]
        n_added = n_term = 0
        sum_raw = sum_pen = 0.0
        for _ in range(self.a.horizon):
            act, _ = self.actor(o)
            x = torch.cat([o, act], 1)
            mean = self.T.net(x)
            s = mean + self.T.std() * torch.randn_like(mean)
            nxt, rew = s[:, :-1], s[:, -1].clamp(self.r_min, self.r_max)
            raw_next = nxt.numpy() * self.std + self.mean
            done = torch.from_numpy(termination(self.env_name, raw_next).astype(np.float32))
            pen = (self.g.net(o) - nxt).norm(dim=1)
            shaped = rew - self.a.lam * pen
            self.add_model(o, act, shaped, nxt, done)
            n_added += o.shape[0]
            n_term += int(done.sum())
            sum_raw += float(rew.sum())
            sum_pen += float(pen.sum())
            keep = done < 0.5
            if not bool(keep.any()):
                break
            o = nxt[keep]
        return dict(rollout_transitions=n_added, rollout_terminated=n_term / max(1, n_added),
                    rollout_raw_reward=sum_raw / max(1, n_added), rollout_penalty=self.a.lam * sum_pen / max(1, n_added))

    def add_model(self, o, a_, r, no, d):
        n = o.shape[0]
        idx = (self.m_ptr + torch.arange(n)) % self.m_cap
        for k, v in (("obs", o), ("act", a_), ("rew", r), ("next_obs", no), ("term", d)):
            self.M[k][idx] = v
        self.m_ptr = (self.m_ptr + n) % self.m_cap
        self.m_size = min(self.m_cap, self.m_size + n)

    def sac_step(self):
        n_real = int(256 * self.a.real_ratio)
        n_fake = 256 - n_real
        b = self.batch(n_real)
        j = torch.randint(0, self.m_size, (n_fake,))
        o, a_, r, no, d = (torch.cat([b[k], self.M[k][j]], 0) for k in ("obs", "act", "rew", "next_obs", "term"))
        alpha = self.log_alpha.detach().exp()
        x = torch.cat([o, a_], 1)
        q1, q2 = self.c1(x).squeeze(-1), self.c2(x).squeeze(-1)
        with torch.no_grad():
            na, nlogp = self.actor(no)
            nx = torch.cat([no, na], 1)
            nq = torch.min(self.c1_t(nx), self.c2_t(nx)).squeeze(-1) - alpha * nlogp
            target = r + 0.99 * (1 - d) * nq
        l1 = ((q1 - target) ** 2).mean()
        self.opt_c1.zero_grad()
        l1.backward()
        self.opt_c1.step()
        l2 = ((q2 - target) ** 2).mean()
        self.opt_c2.zero_grad()
        l2.backward()
        self.opt_c2.step()
        pa, logp = self.actor(o)
        px = torch.cat([o, pa], 1)
        qa = torch.min(self.c1(px), self.c2(px)).squeeze(-1)
        actor_loss = (alpha * logp - qa).mean()
        self.opt_actor.zero_grad()
        actor_loss.backward()
        self.opt_actor.step()
        alpha_loss = -(self.log_alpha * (logp.detach() + self.target_entropy)).mean()
        self.opt_alpha.zero_grad()
        alpha_loss.backward()
        self.opt_alpha.step()
        with torch.no_grad():
            for t, s in zip(list(self.c1_t.parameters()) + list(self.c2_t.parameters()),
                            list(self.c1.parameters()) + list(self.c2.parameters())):
                t.mul_(1 - 0.005).add_(s, alpha=0.005)
        return float(q1.detach().mean()), float(l1.detach())

    @torch.no_grad()
    def evaluate(self, env, seed):
        scores, lengths, fell = [], [], 0
        for ep in range(self.a.eval_episodes):
            obs, _ = env.reset(seed=seed * 1000003 + ep) if ep == 0 else env.reset()
            ret, t = 0.0, 0
            while True:
                x = torch.from_numpy(((np.asarray(obs) - self.mean) / self.std).astype(np.float32)).view(1, -1)
                act, _ = self.actor(x, deterministic=True)
                obs, r, terminated, truncated, _ = env.step(act.numpy().reshape(-1).astype(np.float64))
                ret += r
                t += 1
                if terminated or truncated:
                    fell += int(bool(terminated))
                    break
            scores.append(env.normalised_score(ret))
            lengths.append(t)
        return float(np.mean(scores)), float(np.mean(lengths)), fell / self.a.eval_episodes

    # -- checkpoints --------------------------------------------------------------------------
    MODULES = ("v", "q", "q_target", "g", "T", "opt_v", "opt_q", "opt_g", "opt_T", "actor", "c1", "c2",
               "c1_t", "c2_t", "opt_actor", "opt_c1", "opt_c2", "opt_alpha")

    def save(self, path):
        state = {k: getattr(self, k).state_dict() for k in self.MODULES}
        state.update(log_alpha=self.log_alpha.detach().clone(), M={k: v[:self.m_size].clone() for k, v in self.M.items()},
                     m_ptr=self.m_ptr, m_size=self.m_size, model_step=self.model_step, epoch=self.epoch,
                     history=self.history, phase1_log=self.phase1_log, torch_rng=torch.get_rng_state(),
                     args=vars(self.a))
        tmp = path + ".tmp"
        torch.save(state, tmp)
        os.replace(tmp, path)

    def load(self, path):
        state = torch.load(path)
        for k in self.MODULES:
            getattr(self, k).load_state_dict(state[k])
        with torch.no_grad():
            self.log_alpha.copy_(state["log_alpha"])
        for k, v in state["M"].items():
            self.M[k][:v.shape[0]] = v
        for k in ("m_ptr", "m_size", "model_step", "epoch", "history", "phase1_log"):
            setattr(self, k, state[k])
        torch.set_rng_state(state["torch_rng"])


def load_fit(path, run):
    """T's and g's weights and the state normaliser of an exported sdv fit, into `run`."""
    import struct
    with open(path, "rb") as f:
        buf = f.read()
    pos = 0

    def take(fmt):
        nonlocal pos
        v = struct.unpack_from("<" + fmt, buf, pos)
        pos += struct.calcsize("<" + fmt)
        return v

    def floats(n):
        nonlocal pos
        a = np.frombuffer(buf, dtype="<f4", count=n, offset=pos).copy()
        pos += 4 * n
        return a

    if buf[:8] != b"SDVFITX1":
        sys.exit(f"sdv_torch_reference: {path} is not an exported fit (magic {buf[:8]!r}, expected b'SDVFITX1')")
    pos = 8
    (delta,) = take("I")
    if delta:
        sys.exit(f"sdv_torch_reference: {path} predicts state differences; the authors' models predict s'")
    take("dd")
    (dim,) = take("I")
    if dim != run.O:
        sys.exit(f"sdv_torch_reference: {path} has {dim} state dimensions, the data {run.O}")
    mean, std = floats(dim), floats(dim)
    gap = float(np.max(np.abs(mean - run.mean) / run.std))
    if gap > 1e-3 or float(np.max(np.abs(std / run.std - 1))) > 1e-3:
        sys.exit(f"sdv_torch_reference: {path}'s normaliser differs from this data's (max mean gap {gap:.2g} std)")
    for model in (run.T, run.g):
        (layers,) = take("I")
        linears = [m for m in model.net if isinstance(m, nn.Linear)]
        if layers != len(linears):
            sys.exit(f"sdv_torch_reference: {path}: a model of {layers} layers, expected {len(linears)}")
        with torch.no_grad():
            for lin in linears:
                out, inp = take("II")
                if (out, inp) != tuple(lin.weight.shape):
                    sys.exit(f"sdv_torch_reference: {path}: layer {out}x{inp}, expected {tuple(lin.weight.shape)}")
                lin.weight.copy_(torch.from_numpy(floats(out * inp).reshape(out, inp)))
                lin.bias.copy_(torch.from_numpy(floats(out)))
            (n,) = take("I")
            model.log_std.copy_(torch.from_numpy(floats(n)))
    if pos != len(buf):
        sys.exit(f"sdv_torch_reference: {path}: {len(buf) - pos} bytes left over")


STOP = []  # set by SIGINT / SIGTERM: checkpoint at the next log row or epoch end, then exit


def ask_stop(signum, _frame):
    STOP.append(signum)


def write_rows(path, fields, rows):
    """rows (dicts holding at least `fields`) as a CSV file with those columns, atomically."""
    tmp = path + ".tmp"
    with open(tmp, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(fields)
        for row in rows:
            w.writerow([row[k] for k in fields])
    os.replace(tmp, path)


def fmt_time(s):
    s = int(s)
    return f"{s // 3600}h{s % 3600 // 60:02d}m" if s >= 3600 else f"{s // 60}m{s % 60:02d}s"


def main():
    a = ARGS
    os.makedirs(a.out, exist_ok=True)
    data = load_data(a.data)
    torch.manual_seed(a.seed)
    run = Run(a, data)
    if a.fit:
        load_fit(a.fit, run)
        run.model_step = a.model_steps  # phase 1 is the fit's
        row = dict(step=0, **run.model_fit_rms())
        run.phase1_log.append(row)
        print("fit " + a.fit + ": " + " ".join(f"{k} {v:.4g}" for k, v in row.items() if k != "step"), flush=True)
    ck = os.path.join(a.out, "checkpoint.pt")
    if os.path.exists(ck):
        saved = torch.load(ck)["args"]
        differ = [k for k in ("data", "seed", "alpha", "lam", "real_ratio", "horizon", "model_steps", "fit")
                  if saved.get(k) != getattr(a, k)]
        if differ:
            sys.exit(f"sdv_torch_reference: {ck} was made with other settings ({', '.join(differ)}); "
                     f"use another --out")
        run.load(ck)
        print(f"resumed from {ck}: model step {run.model_step}, epoch {run.epoch}", flush=True)
    with open(os.path.join(a.out, "config.json"), "w") as f:
        json.dump(dict(vars(a), reward_scale=data["scale"], transitions=run.N, env=run.env_name,
                       timeouts_dropped=data["n_dropped"], r_min=run.r_min, r_max=run.r_max,
                       torch=torch.__version__), f, indent=1)
    print(f"{run.env_name}: {run.N} transitions, reward scale {data['scale']:.4f}, r in [{run.r_min:.3f}, "
          f"{run.r_max:.3f}], alpha {a.alpha}, lambda {a.lam}, f {a.real_ratio}, k {a.horizon}", flush=True)
    start = time.time()
    deadline = start + a.stop_after_minutes * 60 if a.stop_after_minutes > 0 else float("inf")
    signal.signal(signal.SIGTERM, ask_stop)
    signal.signal(signal.SIGINT, ask_stop)
    stopping = lambda: STOP or time.time() > deadline  # noqa: E731

    t0, s0 = time.time(), run.model_step
    while run.model_step < a.model_steps:
        out = run.phase1_step()
        run.model_step += 1
        if run.model_step % 10000 == 0 or run.model_step == a.model_steps:
            row = dict(step=run.model_step, **out, **run.model_fit_rms())
            run.phase1_log.append(row)
            write_rows(os.path.join(a.out, "phase1.csv"), list(row), run.phase1_log)
            rate = (run.model_step - s0) / (time.time() - t0)
            print(f"[phase 1] {run.model_step}/{a.model_steps} {rate:.0f} steps/s, left "
                  f"{fmt_time((a.model_steps - run.model_step) / rate)}: "
                  + " ".join(f"{k} {v:.4g}" for k, v in row.items() if k != "step"), flush=True)
            if run.model_step % 50000 == 0 or run.model_step == a.model_steps or stopping():
                run.save(ck)
            if stopping():
                print("stopped and checkpointed; run the same command again to resume", flush=True)
                return 3

    env = sdv.Env(run.env_name)
    log_path = os.path.join(a.out, "policy.csv")
    fields = ["epoch", "score", "eval_len", "eval_fell", "mean_q", "critic_loss", "alpha", "rollout_transitions",
              "rollout_terminated", "rollout_raw_reward", "rollout_penalty", "seconds"]
    # The log is rewritten from the checkpoint's history: epochs logged after the last checkpoint
    # of an interrupted run are run again, not kept twice.
    write_rows(log_path, fields, run.history)
    t0, e0 = time.time(), run.epoch
    while run.epoch < a.epochs:
        te = time.time()
        qs, ls = [], []
        for step in range(a.steps_per_epoch):
            if step == 0:  # the authors' rollout_freq 1000: one rollout per 1000 SAC steps
                ro = run.rollout()
            q, l = run.sac_step()
            qs.append(q)
            ls.append(l)
        run.epoch += 1
        score, length, fell = run.evaluate(env, a.seed * 100000 + run.epoch)
        row = dict(epoch=run.epoch, score=score, eval_len=length, eval_fell=fell, mean_q=float(np.mean(qs)),
                   critic_loss=float(np.mean(ls)), alpha=float(run.log_alpha.exp()), **ro,
                   seconds=time.time() - te)
        run.history.append(row)
        with open(log_path, "a", newline="") as f:
            csv.writer(f).writerow([row[k] for k in fields])
        rate = (run.epoch - e0) / (time.time() - t0)
        print(f"[epoch {run.epoch}/{a.epochs}] score {score:.1f} (len {length:.0f}, fell {fell:.0%}) Q {row['mean_q']:.1f} "
              f"alpha {row['alpha']:.3g} raw r {ro['rollout_raw_reward']:.3f} pen {ro['rollout_penalty']:.3f} "
              f"term {ro['rollout_terminated']:.4f}, left {fmt_time((a.epochs - run.epoch) / rate)}", flush=True)
        if run.epoch % a.checkpoint_every == 0 or run.epoch == a.epochs or stopping():
            run.save(ck)
        if stopping() and run.epoch < a.epochs:
            print("stopped and checkpointed; run the same command again to resume", flush=True)
            return 3
    last = [h["score"] for h in run.history[-11:]]
    report = dict(score_last11=float(np.mean(last)), epochs=run.epoch, phase1=run.phase1_log[-1] if run.phase1_log else None,
                  per_100_epochs=[float(np.mean([h["score"] for h in run.history[i:i + 100]]))
                                  for i in range(0, len(run.history), 100)])
    tmp = os.path.join(a.out, "report.json.tmp")
    with open(tmp, "w") as f:
        json.dump(report, f, indent=1)
    os.replace(tmp, os.path.join(a.out, "report.json"))
    print(f"done: last-11 score {report['score_last11']:.1f}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
