"""``uavbridge sim``: run episodes of a mission with a built-in policy and report."""

from __future__ import annotations

import argparse
import json

from uavbridge.commands.episodes import (
    add_episode_args,
    add_world_args,
    check_episode_args,
    shield_on,
    world_of,
    world_report,
)
from uavbridge.errors import UserError
from uavbridge.mission import load_mission


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser("sim", help="run episodes with the apf expert or a random policy")
    p.add_argument("--mission", default="s4", help="packaged name (s1…s5, p3…p5) or a YAML path")
    from uavbridge.policies.registry import BUILTIN
    p.add_argument("--policy", default="apf", choices=list(BUILTIN))
    add_episode_args(p, episodes=10, seed=0)
    add_world_args(p)
    p.add_argument("--png", help="draw the last episode of env 0 to this PNG")
    return p


def run(args: argparse.Namespace) -> int:
    from uavbridge.policies.registry import env_policy
    from uavbridge.sim.rollout import evaluate

    check_episode_args(args)
    shield = shield_on(args)
    mission = load_mission(args.mission)
    policy, _ = env_policy(args.policy, mission, seed=args.seed)
    world = world_of(args)
    res = evaluate(mission, policy, args.episodes, args.seed, record=bool(args.png),
                   shield=shield, **world)
    fields, lead_line = world_report(mission, world)
    if args.png:
        from uavbridge.sim.render import draw_episode
        try:
            draw_episode(mission, res.trajectory, args.png)
        except OSError as e:
            raise UserError(f"{args.png}: cannot write: {e.strerror}") from None
    if args.json:
        print(json.dumps({"mission": mission.name, "policy": args.policy, **fields,
                          **res.summary()}))
        return 0
    print(res.text(f"{mission.name} · {args.policy} · {res.episodes} episodes · seed {args.seed}"))
    if lead_line:
        print(lead_line)
    if args.png:
        print(f"  drew the last episode of env 0 to {args.png}")
    return 0
