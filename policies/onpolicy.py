"""What the on-policy learners (``mappo.py``, ``ippo.py``) share: the Gaussian policy around
the shipped ``actor_net``, the rollout buffer, GAE(λ), the running value normalizer and
the PPO update step. Functions and small classes only; each learner keeps its own loop.

* :class:`GaussianPolicy`: mean = :func:`~uavbridge.policies.nets.actor_net` (tanh), a
  state-independent learned ``log_std``. The env flies ``clip(sample, −1, 1)``; the
  log-probability is that of the unclipped sample (CleanRL ``ppo_continuous_action``).
  Only the mean ships, so evaluation and ``fly`` use the deterministic actor unchanged.
* :class:`Rollout`: ``T`` steps × ``E`` envs × ``N`` UAVs, torch tensors on the device.
* :func:`gae`: advantages with a per-step bootstrap ``boot`` where an episode ended, so a
  timeout is bootstrapped with V(final_obs) and a terminal step with 0 (or what the
  learner puts there).
* :class:`ValueNorm`: MAPPO's ValueNorm (debiased running mean / mean-square of returns);
  the value net learns normalized returns.
* :func:`ppo_update`: minibatch epochs of the clipped surrogate, the (optionally clipped)
  value loss and the entropy bonus, separate Adam optimizers and grad-norm clips for
  actor and critic (MAPPO's layout).
"""

from __future__ import annotations

import math

import numpy as np
import torch
from torch import nn

from uavbridge.policies.nets import actor_net

LOG_2PI = math.log(2.0 * math.pi)


# -- networks ---------------------------------------------------------------------------
def ortho_init(net: nn.Sequential, out_gain: float) -> nn.Sequential:
    """Orthogonal weights (gain √2 on hidden layers, ``out_gain`` on the last), zero biases:
    the init of CleanRL's and MAPPO's PPO. Changes no layer, so the format stays."""
    linears = [m for m in net if isinstance(m, nn.Linear)]
    for i, m in enumerate(linears):
        nn.init.orthogonal_(m.weight, out_gain if i == len(linears) - 1 else math.sqrt(2.0))
        nn.init.zeros_(m.bias)
    return net


class GaussianPolicy(nn.Module):
    """``N(actor_net(o), exp(log_std)²)``, diagonal; ``mean`` is what ships."""

    def __init__(self, hidden: list[int], log_std_init: float):
        super().__init__()
        self.mean = actor_net(hidden)
        self.log_std = nn.Parameter(torch.full((2,), float(log_std_init)))

    def log_prob(self, obs: torch.Tensor, act: torch.Tensor) -> torch.Tensor:
        z = (act - self.mean(obs)) * torch.exp(-self.log_std)
        return (-0.5 * z * z - self.log_std - 0.5 * LOG_2PI).sum(-1)

    def entropy(self) -> torch.Tensor:
        return (0.5 + 0.5 * LOG_2PI + self.log_std).sum()

    @torch.no_grad()
    def sample(self, obs: torch.Tensor, gen: torch.Generator) -> tuple[torch.Tensor, torch.Tensor]:
        """(unclipped action, its log-prob); the noise comes from the CPU generator ``gen``
        whatever the device, so a run resumes exactly from ``gen``'s saved state."""
        mean = self.mean(obs)
        noise = torch.randn(mean.shape, generator=gen).to(mean.device)
        act = mean + torch.exp(self.log_std) * noise
        return act, (-0.5 * noise * noise - self.log_std - 0.5 * LOG_2PI).sum(-1)


# -- rollout storage and GAE ------------------------------------------------------------
class Rollout:
    """One rollout: ``T`` vectorized steps. ``val`` holds the value net's (normalized)
    outputs, ``boot`` the denormalized bootstrap of steps where the episode ended."""

    def __init__(self, T: int, E: int, N: int, obs_dim: int, state_dim: int,
                 device: torch.device):
        z = lambda *s: torch.zeros(s, dtype=torch.float32, device=device)  # noqa: E731
        self.obs, self.state, self.act = z(T, E, N, obs_dim), z(T, E, state_dim), z(T, E, N, 2)
        self.logp, self.val, self.rew, self.boot = z(T, E, N), z(T, E, N), z(T, E, N), z(T, E, N)
        self.done = z(T, E)
        self.T = T

    def store(self, t: int, **x: torch.Tensor | np.ndarray) -> None:
        for k, v in x.items():
            dst = getattr(self, k)
            dst[t] = torch.as_tensor(v).to(dst.device, dst.dtype)


def gae(rew: torch.Tensor, val: torch.Tensor, last_val: torch.Tensor, done: torch.Tensor,
        boot: torch.Tensor, gamma: float, lam: float) -> torch.Tensor:
    """Generalized advantage estimates [T, …].

    ``val[t]`` = V(o_t); ``last_val`` = V of the observation after the rollout's last step;
    ``done[t]`` (broadcastable to ``rew``) = the episode ended at step t (the env then
    reset: ``val[t+1]`` belongs to the next episode); ``boot[t]`` = the value to bootstrap
    with at such a step: V(final_obs) for a timeout, 0 for a terminal step.

        δ_t = r_t + γ·(done_t ? boot_t : V_{t+1}) − V_t,   A_t = δ_t + γλ·(1 − done_t)·A_{t+1}
    """
    T = rew.shape[0]
    keep = 1.0 - done.to(rew.dtype).expand_as(rew)
    adv = torch.zeros_like(rew)
    nxt = torch.zeros_like(rew[0])
    for t in reversed(range(T)):
        v_next = last_val if t == T - 1 else val[t + 1]
        v_next = keep[t] * v_next + (1.0 - keep[t]) * boot[t]
        delta = rew[t] + gamma * v_next - val[t]
        nxt = delta + gamma * lam * keep[t] * nxt
        adv[t] = nxt
    return adv


class ValueNorm:
    """MAPPO's ValueNorm: debiased exponential running mean and mean-square of the returns.

    ``beta`` close to 1 averages over a long history (MAPPO: 0.99999 per minibatch, in
    effect the whole run); updated once per rollout here. Variance floored at 1e-2.
    float64 internally; normalize/denormalize keep the input's dtype.
    """

    def __init__(self, beta: float = 0.999, eps: float = 1e-5):
        self.beta, self.eps = beta, eps
        self.mean = self.mean_sq = self.debias = 0.0

    def update(self, x: torch.Tensor) -> None:
        x = x.detach().double()
        b = self.beta
        self.mean = b * self.mean + (1.0 - b) * float(x.mean())
        self.mean_sq = b * self.mean_sq + (1.0 - b) * float((x * x).mean())
        self.debias = b * self.debias + (1.0 - b)

    def stats(self) -> tuple[float, float]:
        """(mean, std); (0, 1) before the first update."""
        if self.debias == 0.0:
            return 0.0, 1.0
        d = max(self.debias, self.eps)
        m, sq = self.mean / d, self.mean_sq / d
        return m, math.sqrt(max(sq - m * m, 1e-2))

    def normalize(self, x: torch.Tensor) -> torch.Tensor:
        m, s = self.stats()
        return (x - m) / s

    def denormalize(self, x: torch.Tensor) -> torch.Tensor:
        m, s = self.stats()
        return x * s + m

    def state_dict(self) -> dict:
        return {"beta": self.beta, "mean": self.mean, "mean_sq": self.mean_sq,
                "debias": self.debias}

    def load_state_dict(self, d: dict) -> None:
        self.beta, self.mean, self.mean_sq, self.debias = (float(d["beta"]), float(d["mean"]),
                                                           float(d["mean_sq"]), float(d["debias"]))


class NoNorm(ValueNorm):
    """``value_norm=false``: the identity (the value net learns raw returns)."""

    def update(self, x: torch.Tensor) -> None:
        pass


# -- the PPO update ---------------------------------------------------------------------
def ppo_update(policy: GaussianPolicy, critic: nn.Module, opt_a: torch.optim.Optimizer,
               opt_c: torch.optim.Optimizer, batch: dict[str, torch.Tensor], args,
               gen: torch.Generator, update_actor: bool = True) -> dict[str, float]:
    """``args.epochs`` passes over ``batch`` (flat tensors: ``obs``, ``vin`` (value net
    input), ``act``, ``logp``, ``val`` (old normalized values), ``adv``, ``target``
    (normalized returns)) in ``args.minibatches`` shuffled minibatches each. Uses ``clip``,
    ``clip_vloss``, ``ent_coef``, ``max_grad_norm``, ``target_kl`` (stop the epochs once the
    approximate KL of a minibatch exceeds it; None: never) of ``args``.
    ``update_actor=False``: the value net alone learns (the losses are still reported).
    → mean statistics."""
    B = batch["obs"].shape[0]
    mb = max(1, B // args.minibatches)
    sums = {"pg_loss": 0.0, "v_loss": 0.0, "entropy": 0.0, "approx_kl": 0.0, "clipfrac": 0.0}
    n = 0
    stop = False
    for _ in range(args.epochs):
        order = torch.randperm(B, generator=gen).to(batch["obs"].device)
        for i in range(0, B - mb + 1, mb):
            idx = order[i:i + mb]
            logp = policy.log_prob(batch["obs"][idx], batch["act"][idx])
            log_ratio = logp - batch["logp"][idx]
            ratio = log_ratio.exp()
            adv = batch["adv"][idx]
            pg = torch.max(-adv * ratio, -adv * ratio.clamp(1 - args.clip, 1 + args.clip)).mean()
            ent = policy.entropy()
            if update_actor:
                opt_a.zero_grad(set_to_none=True)
                (pg - args.ent_coef * ent).backward()
                nn.utils.clip_grad_norm_(policy.parameters(), args.max_grad_norm)
                opt_a.step()

            v = critic(batch["vin"][idx]).squeeze(-1)
            tgt = batch["target"][idx]
            v_loss = (v - tgt) ** 2
            if args.clip_vloss:
                old = batch["val"][idx]
                v_clip = old + (v - old).clamp(-args.clip, args.clip)
                v_loss = torch.max(v_loss, (v_clip - tgt) ** 2)
            v_loss = 0.5 * v_loss.mean()
            opt_c.zero_grad(set_to_none=True)
            v_loss.backward()
            nn.utils.clip_grad_norm_(critic.parameters(), args.max_grad_norm)
            opt_c.step()

            with torch.no_grad():
                kl = float(((ratio - 1) - log_ratio).mean())
                sums["clipfrac"] += float(((ratio - 1).abs() > args.clip).float().mean())
            sums["pg_loss"] += float(pg.detach())
            sums["v_loss"] += float(v_loss.detach())
            sums["entropy"] += float(ent.detach())
            sums["approx_kl"] += kl
            n += 1
            if args.target_kl is not None and kl > args.target_kl:
                stop = True
                break
        if stop:
            break
    return {k: v / max(n, 1) for k, v in sums.items()}


def explained_variance(pred: torch.Tensor, target: torch.Tensor) -> float:
    """1 − Var(target − pred) / Var(target) (nan when the targets do not vary)."""
    var = float(target.var())
    return math.nan if var == 0.0 else 1.0 - float((target - pred).var()) / var
