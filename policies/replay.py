"""The off-policy learners' replay buffer and its batch sampling (one-step or n-step)."""

from __future__ import annotations

import numpy as np
import torch

from uavbridge.errors import CheckpointError


class ReplayBuffer:
    """Ring buffer of env-level transitions (all UAVs of one env step together, so a
    centralized critic sees everyone's obs and actions). numpy storage, float32.

    Fields (each first dim = capacity): ``obs`` [N,O], ``state`` [S], ``act`` [N,2],
    ``rew`` [N], ``next_obs`` [N,O], ``next_state`` [S], ``force`` [N,2], ``term`` () (episode
    ended, no bootstrap), ``fail`` () (ended by a collision or leaving the bounds), ``done``
    () (ended for any reason, truncation included: where an n-step return stops).

    ``block`` is the number of envs each :meth:`add` writes (the vectorized env's batch):
    the capacity is a multiple of it, so env ``e``'s next transition sits ``block`` slots
    after this one — which is what :meth:`sample_nstep` walks along.
    """

    def __init__(self, capacity: int, n_uavs: int, obs_dim: int, state_dim: int,
                 act_dim: int = 2, block: int = 1):
        self.block = max(1, int(block))
        self.capacity = max(self.block, int(capacity) // self.block * self.block)
        self.pos, self.size = 0, 0
        C, N = self.capacity, n_uavs
        f = np.float32
        self.data = {
            "obs": np.zeros((C, N, obs_dim), f), "state": np.zeros((C, state_dim), f),
            "act": np.zeros((C, N, act_dim), f), "rew": np.zeros((C, N), f),
            "next_obs": np.zeros((C, N, obs_dim), f), "next_state": np.zeros((C, state_dim), f),
            "force": np.zeros((C, N, 2), f), "term": np.zeros((C,), f),
            "fail": np.zeros((C,), f), "done": np.zeros((C,), f),
        }

    def add(self, **batch: np.ndarray) -> None:
        """Add ``B`` transitions (every field with leading dim ``B``); copies."""
        B = len(batch["obs"])
        idx = (self.pos + np.arange(B)) % self.capacity
        for k, v in self.data.items():
            v[idx] = batch[k] if k in batch else 0
        self.pos = (self.pos + B) % self.capacity
        self.size = min(self.size + B, self.capacity)

    def sample(self, n: int, rng: np.random.Generator, device: torch.device
               ) -> dict[str, torch.Tensor]:
        idx = rng.integers(0, self.size, n)
        out = {k: torch.from_numpy(v[idx]).to(device) for k, v in self.data.items()}
        out["idx"] = out["last"] = torch.from_numpy(idx).to(device)  # rows, for windows
        return out

    def sample_nstep(self, n: int, nstep: int, gamma: float, rng: np.random.Generator,
                     device: torch.device) -> dict[str, torch.Tensor]:
        """``n`` n-step transitions: ``rew`` = Σ_k γ^k r_k over up to ``nstep`` steps of the
        same env, stopping after the first ``done``; ``next_obs``/``next_state``/``term``/
        ``fail`` of the last step included; ``disc`` = γ^m for the m steps summed.
        Starts are drawn among transitions whose ``nstep − 1`` successors are written."""
        B, C = self.block, self.capacity
        span = (nstep - 1) * B
        valid = self.size - span
        if valid <= 0:
            raise ValueError("replay buffer holds fewer steps than the n-step horizon")
        start = (self.pos - self.size + rng.integers(0, valid, n)) % C
        steps = (start[:, None] + B * np.arange(nstep)[None, :]) % C          # [n, nstep]
        d = self.data
        done = d["done"][steps]                                              # [n, nstep]
        alive = np.cumprod(np.concatenate([np.ones((n, 1), np.float32), 1.0 - done[:, :-1]],
                                          axis=1), axis=1)                   # step k counted
        disc = (gamma ** np.arange(nstep, dtype=np.float64)).astype(np.float32)
        rew = (d["rew"][steps] * (alive * disc)[:, :, None]).sum(axis=1)      # [n, N]
        m = alive.sum(axis=1).astype(np.int64)                                # 1 … nstep
        last = (start + B * (m - 1)) % C
        out = {k: d[k][start] for k in ("obs", "state", "act", "force")}
        out.update({k: d[k][last] for k in ("next_obs", "next_state", "term", "fail")})
        out["rew"] = rew.astype(np.float32)
        out["disc"] = (gamma ** m.astype(np.float64)).astype(np.float32)
        out["idx"], out["last"] = start, last  # the rows of the first and the last step
        return {k: torch.from_numpy(np.ascontiguousarray(v)).to(device) for k, v in out.items()}

    def state_dict(self) -> dict:
        n = self.size
        return {"pos": self.pos, "size": n, "capacity": self.capacity,
                **{k: torch.from_numpy(v[:n].copy()) for k, v in self.data.items()}}

    def load_state_dict(self, d: dict) -> None:
        if d["capacity"] != self.capacity:
            raise CheckpointError(f"replay buffer capacity {d['capacity']} ≠ {self.capacity}")
        self.pos, self.size = int(d["pos"]), int(d["size"])
        for k, v in self.data.items():
            if k in d:  # a field added later stays 0 for an older buffer
                v[:self.size] = d[k].numpy()


def sample_batch(buf: ReplayBuffer, n: int, nstep: int, gamma: float,
                 rng: np.random.Generator, device: torch.device) -> dict[str, torch.Tensor]:
    """``n`` env-transitions, n-step if ``nstep > 1``; ``disc`` [n] is the bootstrap
    discount γ^m either way."""
    if nstep > 1:
        return buf.sample_nstep(n, nstep, gamma, rng, device)
    b = buf.sample(n, rng, device)
    b["disc"] = torch.full((n,), gamma, device=device)
    return b
