"""The episode-set options shared by ``sim`` and ``eval`` (see ``sim/rollout.py``), and the
env-world options they share with ``train``."""

from __future__ import annotations

import argparse

from uavbridge.errors import UserError


def add_episode_args(p: argparse.ArgumentParser, episodes: int, seed: int) -> None:
    p.add_argument("--episodes", type=int, default=episodes)
    p.add_argument("--seed", type=int, default=seed, help="env seed of the episode set")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def check_episode_args(args: argparse.Namespace) -> None:
    # Checked here, not by argparse types: argparse would print usage plus the error.
    if args.episodes < 1:
        raise UserError(f"--episodes must be ≥ 1, got {args.episodes}")
    if args.seed < 0:
        raise UserError(f"--seed must be ≥ 0, got {args.seed}")


def add_world_args(p: argparse.ArgumentParser) -> None:
    """``--fidelity`` / ``--nominal``: the env's vehicle (``sim/env_vehicle.py``)."""
    p.add_argument("--fidelity", choices=["real", "env"], default="real",
                   help="real (default): the realistic response, wind and sensors, drawn per "
                   "episode from the mission's ranges; env: the ideal step")
    p.add_argument("--nominal", action="store_true", help="with --fidelity real: calm air and "
                   "perfect sensing and link; the airframe's response stays")


def world_of(args: argparse.Namespace) -> dict:
    """The ``UavEnv`` / ``evaluate`` keywords the world options give."""
    if args.nominal and args.fidelity != "real":
        raise UserError("--nominal: only with --fidelity real (the ideal step has no wind or "
                        "sensors to turn off)")
    return {"fidelity": args.fidelity, "nominal": args.nominal}
