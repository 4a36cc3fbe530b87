"""``uavbridge analyze``: the paper's Table I — entropy of each agent's replay data and the
UAV–target mutual information, estimated on a policy's rollouts (``uavbridge/complexity.py``)."""

from __future__ import annotations

import argparse
import json

from uavbridge.commands.episodes import add_episode_args, check_episode_args


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser("analyze", help="data complexity (paper Table I): entropy and UAV–target "
                       "mutual information of a policy's replay data")
    p.add_argument("--mission", default="s3", help="packaged name (s3, s4, s5: Table I's "
                   "columns) or a YAML path")
    p.add_argument("--policy", default="apf", help="'apf', 'random' or a .pt checkpoint")
    # one step of each episode per agent: --episodes is the estimators' sample size
    add_episode_args(p, episodes=2000, seed=0)
    return p


def _fmt(x: float | None, spec: str = ".3f") -> str:
    return "—" if x is None else format(x, spec)


def text(r: dict) -> str:
    u, t, paper = r["uav"], r["target"], r["paper"] or {}
    head = (f"{r['mission']} · {r['policy']} · {r['episodes']} episodes · seed {r['seed']} · "
            f"one step of each per agent · k = {r['k']}")
    col = (f"paper ({u['count']} UAVs, {t['count']} target{'s' * (t['count'] > 1)})"
           if paper else "paper (no such column)")
    lines = [head, f"  {'':34s}{'ours':>10s}   {col}",
             f"  {'dimension (UAV replay record)':34s}{u['dim']:>10d}   {_fmt(paper.get('dim'), 'd')}"
             f"   (of {u['dim_recorded']} recorded; atoms left out)",
             f"  {'differential entropy, per UAV':34s}{u['de']:>10.3f}   {_fmt(paper.get('de'))}"
             f"   (nats, standardised; {u['de_per_dim']:.3f} per dimension)",
             f"  {'differential entropy, per target':34s}{t['de']:>10.3f}   {'':5s}"
             f"   ({t['dim']} dimensions)",
             f"  {'mutual information, UAV–target':34s}{r['mi']:>10.3f}   {_fmt(paper.get('mi'))}"
             f"   (nats; own data {r['mi_dims'][0]} × target {r['mi_dims'][1]} dimensions)"]
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    from uavbridge.complexity import analyze
    from uavbridge.mission import load_mission
    from uavbridge.policies.registry import env_policy, is_builtin

    check_episode_args(args)
    if not is_builtin(args.policy):
        import torch
        torch.set_num_threads(1)
    mission = load_mission(args.mission)
    policy, _ = env_policy(args.policy, mission, seed=args.seed)
    r = {"policy": args.policy, **analyze(mission, policy, args.episodes, args.seed)}
    print(json.dumps(r) if args.json else text(r))
    return 0
