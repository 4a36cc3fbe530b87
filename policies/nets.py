"""The actor networks every learner ships, and the MLP they are built of.

An actor maps one UAV's observation (``sim/obs_spec.py``) to its tanh-bounded 2-D action;
:func:`actor_net` builds it in the frame a checkpoint records (``meta["actor_frame"]``).
"""

from __future__ import annotations

import torch
from torch import nn

from uavbridge.sim.obs_spec import OBS_DIM, field_names


def mlp(sizes: list[int], out_act: nn.Module | None = None) -> nn.Sequential:
    """Linear layers with ReLU between them; ``out_act`` after the last (if given)."""
    layers: list[nn.Module] = []
    for i in range(len(sizes) - 1):
        layers.append(nn.Linear(sizes[i], sizes[i + 1]))
        if i < len(sizes) - 2:
            layers.append(nn.ReLU())
    if out_act is not None:
        layers.append(out_act)
    return nn.Sequential(*layers)


ACTOR_FRAMES = ("world", "body")
"""How an actor reads its observation: ``world`` as it comes; ``body`` (:class:`BodyFrameActor`)
turned into the UAV's own frame first."""


def _vector_pairs() -> tuple[list[int], list[int]]:
    """Indices (x part, y part) of every relative vector in the observation: each target's,
    neighbour's and obstacle's offset, and the targets' and neighbours' velocities."""
    names = field_names()
    y_of = {"dx": "dy", "vx": "vy", "dvx": "dvy"}
    xs = [i for i, n in enumerate(names) if n.partition(".")[2] in y_of]
    ys = [names.index(f"{names[i].partition('.')[0]}.{y_of[names[i].partition('.')[2]]}")
          for i in xs]
    return xs, ys


class BodyFrameActor(nn.Sequential):
    """An MLP that sees the world from the UAV: every relative vector of the observation is
    turned by −ψ (so "obstacle ahead, a little left" is one input, not a product of the
    heading with an offset, which an MLP fits poorly), and its output, a velocity in the
    body frame, is turned back by +ψ and kept in the unit disc (|a| ≥ 1 is full speed
    anyway). Own position, bounds and heading stay as they are: the bounds are the one
    thing in the world that is not rotation-free. Same parameters as :func:`mlp`, so a
    checkpoint's weights load into either; ``meta["actor_frame"]`` says which it is."""

    def __init__(self, sizes: list[int]):
        super().__init__(*mlp(sizes, nn.Tanh()))
        xs, ys = _vector_pairs()
        self.register_buffer("ix", torch.tensor(xs), persistent=False)
        self.register_buffer("iy", torch.tensor(ys), persistent=False)
        names = field_names()
        self.ic, self.isn = names.index("own.cos_psi"), names.index("own.sin_psi")

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        c, s = obs[..., self.ic:self.ic + 1], obs[..., self.isn:self.isn + 1]
        x, y = obs[..., self.ix], obs[..., self.iy]
        o = obs.clone()
        o[..., self.ix], o[..., self.iy] = c * x + s * y, c * y - s * x
        b = super().forward(o)
        f, l = b[..., 0:1], b[..., 1:2]
        a = torch.cat([c * f - s * l, s * f + c * l], dim=-1)
        return a / a.norm(dim=-1, keepdim=True).clamp(min=1.0)


def actor_net(hidden: list[int], frame: str = "world") -> nn.Sequential:
    """The shared per-UAV actor: local obs → tanh-bounded 2-D action (``frame``: one of
    :data:`ACTOR_FRAMES`)."""
    if frame == "body":
        return BodyFrameActor([OBS_DIM, *hidden, 2])
    if frame != "world":
        raise ValueError(f"actor frame must be one of {ACTOR_FRAMES}, got {frame!r}")
    return mlp([OBS_DIM, *hidden, 2], nn.Tanh())
