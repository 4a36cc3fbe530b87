"""Deterministic evaluation glue: an actor as a rollout policy, and the figures a
checkpoint and the CSV logs keep."""

from __future__ import annotations

import math

import numpy as np
import torch
from torch import nn


def torch_policy(actor: nn.Module, device: str | torch.device = "cpu"):
    """A :data:`uavbridge.sim.rollout.Policy` flying ``actor`` deterministically."""
    dev = torch.device(device)

    @torch.no_grad()
    def act(obs: np.ndarray, env) -> np.ndarray:
        a = actor(torch.from_numpy(np.ascontiguousarray(obs)).to(dev))
        return a.cpu().numpy().astype(np.float32)
    return act


def eval_figures(res) -> dict:
    """The few numbers a checkpoint and the CSV log keep from an EvalResult."""
    d = res.summary()
    d["success_ci95"] = list(d["success_ci95"])
    return {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in d.items()}
