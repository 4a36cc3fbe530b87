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


def _row(label: str, ours: str, paper: str, note: str) -> str:
    return f"  {label:34s}{ours:>8s}  {paper:>6s}   {note}"


def text(r: dict) -> str:
    u, t, paper = r["uav"], r["target"], r["paper"]
    p = {key: "—" for key in ("dim", "de", "mi")} if paper is None else {
        "dim": str(paper["dim"]), "de": f"{paper['de']:.3f}", "mi": f"{paper['mi']:.3f}"}
    col = (f"paper, {u['count']} UAVs and {t['count']} target{'s' * (t['count'] > 1)}"
           if paper else "paper: no such column")
    return "\n".join([
        f"{r['mission']} · {r['policy']} · {r['episodes']} episodes · seed {r['seed']} · "
        f"one step of each per agent · k = {r['k']}",
        _row("", "ours", "paper", f"({col})"),
        _row("dimension (UAV replay record)", str(u["dim"]), p["dim"],
             f"of {u['dim_recorded']} recorded; atoms left out"),
        _row("differential entropy, per UAV", f"{u['de']:.3f}", p["de"],
             f"nats, standardised; {u['de_per_dim']:.3f} per dimension"),
        _row("differential entropy, per target", f"{t['de']:.3f}", "",
             f"{t['dim']} dimensions"),
        _row("mutual information, UAV–target", f"{r['mi']:.3f}", p["mi"],
             f"nats; own data {r['mi_dims'][0]} × target {r['mi_dims'][1]} dimensions")])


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
