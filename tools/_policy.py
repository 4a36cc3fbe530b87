"""What the policy diagnostics in tools/ share: their command line and the policy to fly."""

from __future__ import annotations

import argparse

import torch

from uavbridge.mission import Mission, load_mission
from uavbridge.policies.registry import env_policy
from uavbridge.seeds import HELD_OUT_SEED
from uavbridge.sim.obs_lead import parse_lead
from uavbridge.sim.rollout import Policy


def parse(doc: str, policy: str = "apf", episodes: int = 500) -> tuple:
    """``--mission --policy --episodes --seed --lead --speed`` → (args, mission, policy). ``--policy`` is a
    checkpoint or ``apf`` (the field itself, which needs the env's force)."""
    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    ap.add_argument("--mission", default="s5")
    ap.add_argument("--policy", default=policy, help="a checkpoint, or apf")
    ap.add_argument("--episodes", type=int, default=episodes)
    ap.add_argument("--seed", type=int, default=HELD_OUT_SEED)
    ap.add_argument("--lead", default="auto", help="auto|off|SECONDS (sim/obs_lead.py)")
    ap.add_argument("--speed", default="ground", choices=["ground", "air"],
                    help="the action's speed over the ground or as airspeed (sim/wind_triangle.py)")
    a = ap.parse_args()
    a.lead = parse_lead(a.lead)
    torch.set_num_threads(1)
    m: Mission = load_mission(a.mission)
    fly: Policy = env_policy(a.policy, m, seed=a.seed)[0]
    return a, m, fly
