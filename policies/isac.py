"""ISAC baseline: independent soft actor-critic learners — MASAC (``policies/masac.py``)
with each agent's twin critics on its *own* observation and action only, Q_k(o_i, a_i),
input 81 + 2: no global state, no other UAV's action (every UAV sees the others only as
part of its environment). Everything else is MASAC's and runs through the same code:
parameter sharing (one actor, one pair of critics for all UAVs, each UAV trained on its own
reward), tanh-squashed Gaussian actor exported as the deterministic tanh(μ) ``actor_net``,
automatic entropy tuning (target −2 per agent), ``nstep`` / ``fail_value``, logging,
evaluation, checkpoint selection and exact resume.

Recommended: as MASAC.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

from uavbridge.policies import masac


@dataclass
class Args(masac.Args):
    """MASAC's arguments (:class:`uavbridge.policies.masac.Args`)."""


def train(args: Args, log=print) -> dict:
    """Train per ``args``; returns :meth:`Run.finish`'s summary."""
    return masac.train(args, log, centralized=False)


ARG_FIELDS = [f.name for f in fields(Args)]
