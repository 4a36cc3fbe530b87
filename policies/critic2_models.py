"""MCDDPG's learned and statistical Critic2 variants, the paper's Fig. 12–13 ablation
(``--set critic2=lstm|arima``; the paper names LSTM+MLP and ARIMA+MLP and defines neither;
docs/mcddpg.md, "Critic2 variants", says what each fits and predicts and why).

* :class:`ArimaSetpoint` (``arima``): an ARIMA(p, 1, 0) model (Box & Jenkins 1970) of the
  targets' motion — the once-differenced target position per axis, ``Δx_t = Σ_k φ_k
  Δx_{t−k} + e_t``, one coefficient vector for every target, axis and env — fitted online
  by exponentially weighted least squares. Its forecast of the nearest target, ``h`` steps
  ahead (``h`` = the UAV's time to get there at full speed), replaces the field: the UAV's
  velocity setpoint points at the forecast, and Critic2 scores the action's distance to
  it exactly like the ``velocity`` form (``q = −‖a − a_AR‖²``). It knows nothing of
  obstacles, other UAVs or the formation: a statistical model of the data, not the
  physical model.
* :class:`LstmCritic` (``lstm``): a second *learned* critic, ``Q₂(o_{t−k+1…t}, a)``: an
  LSTM (Hochreiter & Schmidhuber 1997) over the UAV's last ``k`` own observations, then an
  MLP on its last hidden state and the UAV's action; trained by TD on the UAV's own reward
  like Critic1 (target networks, the same n-step target and ``fail_value``), it sees the
  UAV's history where Critic1 sees the global state.
"""

from __future__ import annotations

import copy
import math

import numpy as np
import torch
from torch import nn

from uavbridge.policies.critics import soft_update, td_target
from uavbridge.policies.nets import mlp
from uavbridge.policies.replay import ReplayBuffer
from uavbridge.sim.vehicle import S_X, S_Y


# -- ARIMA: a statistical model of the target's motion --------------------------------------
class ArimaSetpoint:
    """Online ARIMA(p, 1, 0) of the target positions → each UAV's velocity setpoint [E, N, 2]
    (stored where the field's force goes: Critic2's ``velocity`` form reads it)."""

    def __init__(self, mission, num_envs: int, p: int = 3, forget: float = 0.999,
                 horizon: int = 40, ridge: float = 1e-6):
        self.p, self.forget, self.horizon, self.ridge = p, forget, horizon, ridge
        self.step_len = mission.uav.max_speed * mission.world.dt  # u per step at full speed
        self.slow_r = mission.task.ring.outer  # inside it the setpoint slows down
        T = mission.targets.count
        self.hist = np.zeros((num_envs, T, 2, p))   # last p differences, newest first
        self.prev = np.zeros((num_envs, T, 2))      # last positions
        self.age = np.zeros(num_envs, np.int64)     # steps seen since the env's reset
        self.A = np.zeros((p, p))
        self.b = np.zeros(p)

    @property
    def phi(self) -> np.ndarray:
        return np.linalg.solve(self.A + self.ridge * np.eye(self.p), self.b)

    def observe(self, env) -> np.ndarray:
        """Take the targets' new positions (one env step later, or after a reset), refit,
        and return the setpoints for the state the env is now in."""
        pos = env.tgt[..., [S_X, S_Y]].astype(np.float64)        # [E, T, 2]
        fresh = env.steps == 0                                   # just reset: a new series
        self.age = np.where(fresh, 0, self.age + 1)
        diff = pos - self.prev
        fit = self.age > self.p  # (every target is present in the env)
        if fit.any():  # a regressor row per (env, target, axis) with p past differences
            X = self.hist[fit].reshape(-1, self.p)
            y = diff[fit].reshape(-1)
            self.A = self.forget * self.A + X.T @ X
            self.b = self.forget * self.b + X.T @ y
        keep = (self.age > 0)[:, None, None, None]
        new = np.concatenate([diff[..., None], self.hist[..., :-1]], axis=-1)
        self.hist = np.where(keep, new, 0.0)
        self.prev = pos
        return self.setpoint(env, pos)

    def forecast(self, pos: np.ndarray) -> np.ndarray:
        """[E, T, horizon, 2]: the model's positions 1 … horizon steps ahead."""
        phi, h = self.phi, self.hist.copy()
        out = np.empty((*pos.shape[:2], self.horizon, 2))
        x = pos.copy()
        for k in range(self.horizon):
            d = h @ phi
            x = x + d
            out[:, :, k] = x
            h = np.concatenate([d[..., None], h[..., :-1]], axis=-1)
        return out

    def setpoint(self, env, pos: np.ndarray) -> np.ndarray:
        uav = env.uav[..., [S_X, S_Y]].astype(np.float64)        # [E, N, 2]
        rel = pos[:, None] - uav[:, :, None]                     # [E, N, T, 2]
        dist = np.linalg.norm(rel, axis=-1)
        j = dist.argmin(-1)                                      # nearest target [E, N]
        e = np.arange(len(uav))[:, None]
        k = np.clip(np.rint(dist[e, np.arange(uav.shape[1]), j] / self.step_len), 1,
                    self.horizon).astype(np.int64) - 1
        aim = self.forecast(pos)[e, j, k] - uav                  # [E, N, 2]
        n = np.linalg.norm(aim, axis=-1, keepdims=True)
        return (aim / np.maximum(n, self.slow_r)).astype(np.float32)

    def state_dict(self) -> dict:
        return {k: torch.from_numpy(np.asarray(getattr(self, k)).copy())
                for k in ("hist", "prev", "age", "A", "b")}

    def load_state_dict(self, d: dict) -> None:
        for k in ("hist", "prev", "age", "A", "b"):
            setattr(self, k, d[k].numpy().copy())


# -- LSTM: a recurrent learned critic ----------------------------------------------------------
class LstmQ(nn.Module):
    """``Q(o_{t−k+1…t}, a)``: LSTM over the observation window, MLP on [h_k, a]."""

    def __init__(self, obs_dim: int, hidden: int, head: list[int]):
        super().__init__()
        self.lstm = nn.LSTM(obs_dim, hidden, batch_first=True)
        self.head = mlp([hidden + 2, *head, 1])

    def encode(self, hist: torch.Tensor) -> torch.Tensor:
        """``hist`` [..., k, O] → the LSTM's last hidden state [..., hidden]."""
        _, (h, _) = self.lstm(hist.reshape(-1, *hist.shape[-2:]))
        return h[-1].reshape(*hist.shape[:-2], -1)

    def value(self, h: torch.Tensor, act: torch.Tensor) -> torch.Tensor:
        """The MLP head on an encoded window ``h`` and ``act`` [..., 2] → [...]."""
        return self.head(torch.cat([h, act], -1)).squeeze(-1)

    def forward(self, hist: torch.Tensor, act: torch.Tensor) -> torch.Tensor:
        return self.value(self.encode(hist), act)


def window(buf: ReplayBuffer, idx: np.ndarray, k: int) -> np.ndarray:
    """[n, k, N, O]: the observations of the ``k`` steps of the same env ending at buffer
    rows ``idx`` (oldest first). Steps before the episode's start (a ``done`` between) or
    before the oldest row held repeat the first step of the window that is valid."""
    B, C, d = buf.block, buf.capacity, buf.data
    age = (idx - (buf.pos - buf.size)) % C // B                  # steps of this env held before
    out = np.empty((len(idx), k, *d["obs"].shape[1:]), np.float32)
    cur = idx.copy()
    alive = np.ones(len(idx), bool)
    out[:, k - 1] = d["obs"][idx]
    for j in range(1, k):
        prev = (idx - j * B) % C
        alive &= (age >= j) & (d["done"][prev] == 0)
        cur = np.where(alive, prev, cur)
        out[:, k - 1 - j] = d["obs"][cur]
    return out


class LstmCritic:
    """The learned Critic2: network, target network, optimizer, TD update, action gradient."""

    def __init__(self, actor_t: nn.Module, k: int, hidden: int, head: list[int], lr: float,
                 obs_dim: int, device: torch.device):
        self.k, self.dev, self.actor_t = k, device, actor_t
        self.net = LstmQ(obs_dim, hidden, head).to(device)
        self.net_t = copy.deepcopy(self.net)
        self.opt = torch.optim.Adam(self.net.parameters(), lr=lr)
        self.loss = float("nan")  # the last TD loss, for the training log (Fig. 12(a))

    def windows(self, buf: ReplayBuffer, b: dict) -> tuple[torch.Tensor, torch.Tensor]:
        """(this step's window, the bootstrap step's) [n, N, k, O] for a sampled batch."""
        idx, last = b["idx"].cpu().numpy(), b["last"].cpu().numpy()
        now = torch.from_numpy(window(buf, idx, self.k)).to(self.dev)
        nxt = torch.from_numpy(window(buf, last, self.k)).to(self.dev)
        # the bootstrap window: the last step's window shifted on by its next observation
        nxt = torch.cat([nxt[:, 1:], b["next_obs"][:, None]], 1)
        return now.transpose(1, 2), nxt.transpose(1, 2)

    def update(self, b: dict, now: torch.Tensor, nxt: torch.Tensor,
               fail_value: float | None, tau: float, max_grad_norm: float
               ) -> tuple[float, torch.Tensor]:
        """One TD step; → (the weight-gradient norm of its loss, DDP's G₂; the encoded
        windows, detached, for :meth:`q`: the LSTM runs once per batch, not again for the
        actor's action gradient, which needs only the head)."""
        with torch.no_grad():
            q_next = self.net_t(nxt, self.actor_t(b["next_obs"]))
            y = td_target(b, q_next, fail_value)
        h = self.net.encode(now)
        loss = ((self.net.value(h, b["act"]) - y) ** 2).mean()
        self.opt.zero_grad(set_to_none=True)
        loss.backward()
        g = float(nn.utils.clip_grad_norm_(self.net.parameters(), max_grad_norm))
        self.opt.step()
        soft_update(self.net_t, self.net, tau)
        self.loss = float(loss.detach())
        return (g if math.isfinite(g) else float("nan")), h.detach()

    def q(self, h: torch.Tensor, act: torch.Tensor) -> torch.Tensor:
        """Q₂ of ``act`` on windows :meth:`update` encoded (the head after its step)."""
        return self.net.value(h, act)

    def parts(self) -> dict:
        """What an exact resume saves."""
        return {"c2_net": self.net, "c2_net_t": self.net_t, "c2_opt": self.opt}
