"""The centralized critics' pieces (MCDDPG's Critic1, MADDPG, MASAC): the per-agent input,
target-network soft updates and the n-step TD target."""

from __future__ import annotations

import torch
from torch import nn


def soft_update(target: nn.Module, source: nn.Module, tau: float) -> None:
    with torch.no_grad():
        for t, s in zip(target.parameters(), source.parameters()):
            t.lerp_(s, tau)


def cyclic_perm(n: int) -> torch.Tensor:
    """``perm[i] = [i, i+1, …, i−1] mod n``: agent i's own action first."""
    return (torch.arange(n)[:, None] + torch.arange(n)[None, :]) % n


def critic_input(obs: torch.Tensor, state: torch.Tensor, act: torch.Tensor,
                 perm: torch.Tensor, own_act: torch.Tensor | None = None) -> torch.Tensor:
    """[B, N, O + S + 2N]: per agent own obs, global state, own action, others' actions.
    ``own_act`` (if given) replaces the own-action slot, so gradients flow only there."""
    B, N, _ = obs.shape
    rolled = act[:, perm]                       # [B, N, N, 2], own first
    if own_act is not None:
        rolled = torch.cat([own_act[:, :, None], rolled[:, :, 1:]], dim=2)
    return torch.cat([obs, state[:, None].expand(B, N, state.shape[-1]),
                      rolled.reshape(B, N, 2 * N)], dim=-1)


def td_target(b: dict[str, torch.Tensor], q_next: torch.Tensor,
              fail_value: float | None) -> torch.Tensor:
    """``y = r + γ^m (1 − term) q_next`` per UAV ([B, N]); with ``fail_value`` (the value
    of paying the step reward forever) a failed episode's end bootstraps from it instead
    of 0."""
    boot = (b["disc"] * (1.0 - b["term"]))[:, None] * q_next
    y = b["rew"] + boot
    if fail_value is not None:
        y = y + (b["disc"] * fail_value * b["fail"])[:, None]
    return y
