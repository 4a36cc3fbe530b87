"""MAPPO with the reward shaped by MCDDPG's potential field: the baseline that gets the
same prior as MCDDPG, as a reward instead of as a critic (issue: "is a model critic better
than shaping with the same model?"). MAPPO's arguments and loop (``mappo.py``) unchanged,
plus one term on the reward PPO learns from:

    r'_t = r_t + c · q_F(F(s_t), a_t),   q_F = −‖a − apf_action(F)‖²   ∈ [−(1 + √2)², 0]

— MCDDPG's Critic2 (``critic2=velocity``, its default): the squared distance of the
flown action to the field's velocity setpoint, the ``apf`` expert's action (sim/apf.py).

**Not potential-based, and why.** Ng, Harada & Russell (1999) shaping ``F = γΦ(s') −
Φ(s)`` keeps the optimal policy, but needs a potential Φ. sim/apf.py's field is a
guidance field, not the gradient of one: its attraction flies tangents onto orbit
circles (it has curl), slot spacing and the obstacle steering act on the summed force,
and the norm is capped — no Φ with F = −∇Φ exists, and a distance-to-slot potential
would be a different, weaker prior than the one MCDDPG's Critic2 uses. So this is an
action-dependent bonus: it *can* move the optimum toward the expert (which is exactly
the prior being compared), and ``shape_anneal_steps`` fades it out to recover the
env's own objective late in training.

**Failure stays the worst outcome.** The bonus is ≤ 0, so the value a failed episode's
end bootstraps from (MAPPO's ``fail_value``) is the step cost plus the worst bonus,
(r_step − (1 + √2)²·c) / (1 − γ): crashing never ends a shaped penalty early for profit.
Only the env's reward is logged and evaluated; the shaped one is PPO's alone.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from uavbridge.errors import UserError
from uavbridge.policies import mappo
from uavbridge.sim.apf import apf_action


@dataclass
class Args(mappo.Args):
    """MAPPO's arguments (``mappo.Args``) and the shaping term's."""

    shape_coef: float = 0.1
    """c: weight of the Critic2 term per step (the step reward is −0.1; a random action
    scores q_F ≈ −1, the expert's 0)"""
    shape_anneal_steps: int = 0
    """fade c linearly to 0 over this many env-steps (0: constant)"""

    def check(self) -> None:
        if self.shape_coef < 0 or self.shape_anneal_steps < 0:
            raise UserError("--set shape_coef and shape_anneal_steps must be ≥ 0")
        super().check()


class FieldShaping:
    """The ``prior`` ``mappo.train`` takes: the Critic2 bonus, no warm start."""

    warm_start = None

    def hold_actor(self, updates: int) -> bool:
        return False

    def __init__(self, coef: float, anneal_steps: int):
        self.coef, self.anneal = coef, anneal_steps
        # a in the box [−1, 1]², a_F in the unit disc: ‖a − a_F‖ ≤ √2 + 1
        self.worst_bonus = -(1.0 + math.sqrt(2.0)) ** 2 * coef

    def weight(self, env_steps: int) -> float:
        if self.anneal <= 0:
            return self.coef
        return self.coef * max(0.0, 1.0 - env_steps / self.anneal)

    def bonus(self, act: np.ndarray, force: np.ndarray, env_steps: int) -> np.ndarray:
        """c · q_F per UAV [E, N] for the flown actions ``act`` [E, N, 2] in the state whose
        field is ``force``."""
        gap = act - apf_action(force)
        return (-self.weight(env_steps) * (gap * gap).sum(-1)).astype(np.float32)


def train(args: Args, log=print) -> dict:
    """Train per ``args``; returns a summary dict (also what the CLI prints)."""
    return mappo.train(args, log, algo="mappo_shaped",
                       prior=FieldShaping(args.shape_coef, args.shape_anneal_steps))


ARG_FIELDS = [f.name for f in fields(Args)]
