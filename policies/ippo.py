"""IPPO: independent PPO — MAPPO with a decentralized value function V(o_i) (de Witt et al.
2020, "Is Independent Learning All You Need in the StarCraft Multi-Agent Challenge?"; Yu
et al. 2022 run both from one codebase by the same switch). A baseline for MCDDPG.

Everything but the value net's input is MAPPO's, so this file is MAPPO's arguments and
loop (``mappo.py``) with ``centralized=False``: the value net sees only the UAV's own
81-wide observation, never the global state, so it does not grow with N and each UAV
learns as if alone among the others (who are part of its environment). The actor is
shared by all UAVs (parameter sharing, as MCDDPG and MAPPO), and the checkpoint is
MCDDPG's format. A copy of the loop would be 150 lines that must never drift apart from
MAPPO's — the comparison is only fair while they are the same code.

Tuned with MAPPO: the same defaults.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

from uavbridge.policies import mappo


@dataclass
class Args(mappo.Args):
    """IPPO's arguments: MAPPO's (``mappo.Args``, one docstring per field there)."""


def train(args: Args, log=print) -> dict:
    """Train per ``args``; returns a summary dict (also what the CLI prints)."""
    return mappo.train(args, log, algo="ippo", centralized=False)


ARG_FIELDS = [f.name for f in fields(Args)]
