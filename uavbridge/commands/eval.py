"""``uavbridge eval``: measure a policy checkpoint (or the apf / random references)."""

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
from uavbridge.seeds import HELD_OUT_SEED


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser("eval", help="evaluate a policy checkpoint, or apf / random")
    p.add_argument("--policy", required=True, help="a .pt checkpoint (a bare name resolves in "
                   "the packaged policies/ folder), 'apf' or 'random'")
    p.add_argument("--mission", help="mission to fly (default: the checkpoint's; required "
                   "for apf / random)")
    add_episode_args(p, episodes=1000, seed=HELD_OUT_SEED)  # fly --episodes N: the same set
    add_world_args(p)
    p.add_argument("--device", default="cpu")
    p.add_argument("--png", help="draw the first episodes of the set, one panel each, to this PNG")
    p.add_argument("--png-episodes", type=int, default=9, help="panels in --png (default 9)")
    return p


def draw_samples(args: argparse.Namespace, mission, policy, shield: bool) -> None:
    from uavbridge.sim.episode_grid import draw_grid, sample_episodes
    k = min(args.png_episodes, args.episodes)
    try:
        draw_grid(sample_episodes(mission, policy, args.seed, k, shield=shield,
                                  **world_of(args)), args.png,
                  f"{mission.name} · {args.policy} · seed {args.seed}")
    except OSError as e:
        raise UserError(f"{args.png}: cannot write: {e.strerror}") from None


def run(args: argparse.Namespace) -> int:
    from uavbridge.mission import load_mission
    from uavbridge.policies.registry import checkpoint_mission, env_policy, is_builtin
    from uavbridge.sim.rollout import evaluate

    check_episode_args(args)
    shield = shield_on(args)
    builtin = is_builtin(args.policy)
    if not builtin:
        import torch
        torch.set_num_threads(2)
    if args.png and not 1 <= args.png_episodes <= 64:
        raise UserError(f"--png-episodes must be in 1…64, got {args.png_episodes}")
    mission = load_mission(args.mission or ("s4" if builtin else checkpoint_mission(args.policy)))
    policy, meta = env_policy(args.policy, mission, seed=args.seed, device=args.device)
    world = world_of(args)
    res = evaluate(mission, policy, args.episodes, args.seed, shield=shield, **world)
    if args.png:
        draw_samples(args, mission, policy, shield)
    fields, lead_line = world_report(mission, world)
    if args.json:
        out = {"mission": mission.name, "policy": args.policy, "seed": args.seed,
               **fields, **res.summary()}
        if not builtin:
            out["trained_env_steps"] = meta.get("env_steps")
        print(json.dumps(out))
        return 0
    print(res.text(f"{mission.name} · {args.policy} · {res.episodes} episodes · seed {args.seed}"))
    if lead_line:
        print(lead_line)
    return 0
