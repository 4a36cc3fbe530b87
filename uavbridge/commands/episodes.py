"""The episode-set options shared by ``sim`` and ``eval`` (see ``sim/rollout.py``), the
``--shield`` switch they share with ``fly``, and the env-world options they share with
``train``."""

from __future__ import annotations

import argparse

from uavbridge.errors import UserError


def add_episode_args(p: argparse.ArgumentParser, episodes: int, seed: int) -> None:
    p.add_argument("--episodes", type=int, default=episodes)
    p.add_argument("--seed", type=int, default=seed, help="env seed of the episode set")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    add_shield_arg(p)


def add_shield_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("--shield", default="on", help="on|off: the safety shield between the "
                   "policy and the vehicles (sim/shield.py; default on)")


def shield_on(args: argparse.Namespace) -> bool:
    if args.shield not in ("on", "off"):
        raise UserError(f"--shield must be on or off, got {args.shield!r}")
    return args.shield == "on"


def check_episode_args(args: argparse.Namespace) -> None:
    # Checked here, not by argparse types: argparse would print usage plus the error.
    if args.episodes < 1:
        raise UserError(f"--episodes must be ≥ 1, got {args.episodes}")
    if args.seed < 0:
        raise UserError(f"--seed must be ≥ 0, got {args.seed}")


def add_world_args(p: argparse.ArgumentParser) -> None:
    """``--fidelity`` / ``--nominal``: the env's vehicle (``sim/env_vehicle.py``);
    ``--lead``: how far its observation is led."""
    p.add_argument("--fidelity", choices=["real", "env"], default=None,
                   help="real (default; train: the recipe's): the realistic response, wind and "
                   "sensors, drawn per episode from the mission's ranges; env: the ideal step")
    p.add_argument("--nominal", action="store_true", help="with --fidelity real: calm air and "
                   "perfect sensing and link; the airframe's response stays")
    add_lead_arg(p)
    add_speed_arg(p)


def add_speed_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("--speed", choices=["ground", "air"], default=None,
                   help="what the policy's speed means on the realistic vehicle: ground "
                   "(default; train: the recipe's, air): sent as the airspeed that flies it "
                   "over the ground in the estimated wind (sim/wind_triangle.py); air: sent as "
                   "it is")


def add_lead_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("--lead", default="auto", help="auto|off|SECONDS: the observation led over "
                   "the sensor and link delays (sim/obs_lead.py); auto: the mission's expected "
                   "delays on the realistic vehicle, none on the ideal step or --nominal")


def lead_of(args: argparse.Namespace) -> float | None:
    """``--lead`` → seconds, or ``None`` for ``auto``."""
    from uavbridge.sim.obs_lead import parse_lead
    try:
        return parse_lead(getattr(args, "lead", "auto"))
    except ValueError as e:
        raise UserError(f"--{e}") from None


def world_of(args: argparse.Namespace) -> dict:
    """The ``UavEnv`` / ``evaluate`` keywords the world options give."""
    fidelity = args.fidelity or "real"
    if args.nominal and fidelity != "real":
        raise UserError("--nominal: only with --fidelity real (the ideal step has no wind or "
                        "sensors to turn off)")
    return {"fidelity": fidelity, "nominal": args.nominal, "lead": lead_of(args),
            "speed": getattr(args, "speed", None) or "ground"}


def world_report(mission, world: dict) -> tuple[dict, str | None]:
    """The world of ``world_of`` as a report gives it: (JSON fields — the effective lead in
    seconds — , a line on the lead for the text report, or None when there is none)."""
    from uavbridge.sim.env import effective_fidelity, world_lead
    world = {**world, "fidelity": effective_fidelity(mission, world["fidelity"])}
    own, tgt = world_lead(mission, world["fidelity"], world["nominal"], world["lead"])
    line = None
    if (own, tgt) != (0.0, 0.0):
        line = (f"  observation    led {own:.3f} s (targets {tgt:.3f} s) over the sensor and "
                f"link delays{'' if world['lead'] is None else ' (--lead)'}")
    return {**world, "lead": own, "lead_targets": tgt}, line
