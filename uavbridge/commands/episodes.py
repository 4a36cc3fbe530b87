"""The episode-set options shared by ``sim`` and ``eval`` (see ``sim/rollout.py``)."""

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
