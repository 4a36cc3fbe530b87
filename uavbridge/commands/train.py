"""``uavbridge train``: train a policy (MCDDPG or a baseline) and write a checkpoint.

What a run uses, each layer over the one before: the algorithm's ``Args`` defaults, the
mission's recipe (``policies/recipes.yaml``), the options given here, then ``--set``."""

from __future__ import annotations

import argparse
import json

from uavbridge.errors import UserError


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    from uavbridge.policies.algos import ALGOS
    from uavbridge.policies.mcddpg import Args
    d = Args()
    p = sub.add_parser("train", help="train a policy (MCDDPG or a baseline) and write a .pt "
                       "checkpoint")
    p.add_argument("--mission", default=d.mission,
                   help="packaged name (s1…s5, p3…p5) or a YAML path")
    p.add_argument("--algo", default="mcddpg", choices=list(ALGOS),
                   help="; ".join(f"{k}: {v}" for k, v in ALGOS.items()))
    p.add_argument("--out", default=None, help="policy checkpoint to write (default: "
                   "policy.pt in the run folder)")
    b = p.add_mutually_exclusive_group()
    b.add_argument("--minutes", type=float, help="wall-clock budget (total over resumes; "
                   "default: the recipe's)")
    b.add_argument("--env-steps", type=int, help="env-step budget (total over resumes)")
    p.add_argument("--seed", type=int, help=f"training seed (default: the recipe's, else {d.seed})")
    p.add_argument("--envs", type=int, help=f"parallel training envs (default {d.envs})")
    from uavbridge.commands.episodes import add_world_args
    add_world_args(p)
    p.add_argument("--resume", metavar="RUN_DIR", help="continue the run in this folder exactly, "
                   "with its own arguments (give the new total --minutes / --env-steps)")
    p.add_argument("--run-dir", help="log folder (default runs/<mission>-<algo>-…-<UTC time>)")
    p.add_argument("--beta", default=None, help="mcddpg only: 'ddp' (default) or a fixed "
                   "Critic1 weight in [0, 1]: 0 = no Critic1, 1 = no Critic2")
    p.add_argument("--device", default=d.device, help="torch device: cpu or cuda")
    p.add_argument("--threads", type=int, help=f"torch CPU threads (default {d.threads})")
    p.add_argument("--eval-every", type=float, dest="eval_every_s",
                   help=f"seconds between evaluations (default {d.eval_every_s:g})")
    p.add_argument("--eval-episodes", type=int, help=f"default {d.eval_episodes}")
    p.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE",
                   help="override any field of the algorithm's Args (policies/<algo>.py; "
                   "repeatable), the recipe's included")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    return p


def _coerce(cur, text: str):
    if isinstance(cur, bool):
        return text.lower() in ("1", "true", "yes")
    if isinstance(cur, int):
        return int(text)
    if isinstance(cur, float) or cur is None:
        try:
            return float(text)
        except ValueError:
            return text
    if isinstance(cur, list):  # element type from the default's (ints for layer sizes)
        conv = float if any(isinstance(x, float) for x in cur) else int
        return [conv(x) for x in text.split(",") if x]
    return text


def run(args: argparse.Namespace) -> int:
    if args.envs is not None and args.envs < 1:
        raise UserError(f"--envs must be ≥ 1, got {args.envs}")
    if args.resume:
        if args.minutes is None and args.env_steps is None:
            raise UserError("give a budget: --minutes M or --env-steps N")
        return _resume(args)
    mod, a = build_args(args)
    return _report(mod.train(a), args)


def build_args(args: argparse.Namespace):
    """A fresh run's (learner module, its ``Args``): defaults, the recipe, the options,
    ``--set``."""
    from uavbridge.mission import MISSIONS_DIR, load_mission, resolve_mission_path
    from uavbridge.policies.algos import algo_module
    from uavbridge.policies.recipes import recipe

    from uavbridge.commands.episodes import world_of
    mod = algo_module(args.algo)
    if args.beta is not None and args.algo != "mcddpg":
        raise UserError(f"--beta is MCDDPG's critic weight; --algo {args.algo} has none")
    mission = load_mission(args.mission)  # fail early on a bad mission
    packaged = resolve_mission_path(args.mission).resolve().parent == MISSIONS_DIR.resolve()
    fields = recipe(mission.name, args.algo, mod.ARG_FIELDS) if packaged else {}
    if args.minutes is not None or args.env_steps is not None:  # the budget given replaces it
        fields.pop("minutes", None)
        fields.pop("env_steps", None)
    given = dict(mission=args.mission, seed=args.seed, envs=args.envs, minutes=args.minutes,
                 env_steps=args.env_steps, threads=args.threads, eval_every_s=args.eval_every_s,
                 eval_episodes=args.eval_episodes, out=args.out, run_dir=args.run_dir,
                 beta=args.beta, **world_of(args))
    if args.fidelity is None:  # not given: the recipe's (the shipped policies' world)
        given.pop("fidelity")
    if args.speed is None:  # not given: the learner's (the world the sweep's cells trained in)
        given.pop("speed")
    fields.update({k: v for k, v in given.items() if v is not None})
    fields.update(device=args.device, resume=None, progress=not args.no_progress)
    a = mod.Args(**{k: v for k, v in fields.items() if k in mod.ARG_FIELDS})
    apply_sets(a, mod.ARG_FIELDS, args.set)
    if a.minutes is None and a.env_steps is None:
        raise UserError("give a budget: --minutes M or --env-steps N (no recipe has one for "
                        f"{mission.name} {args.algo})")
    return mod, a


def apply_sets(a, fields: list[str], sets: list[str]) -> None:
    """``--set FIELD=VALUE`` onto the dataclass ``a``, each value coerced to the field's type."""
    for kv in sets:
        k, eq, v = kv.partition("=")
        k = k.strip().replace("-", "_")
        if k not in fields or not eq:
            raise UserError(f"--set {kv}: unknown field (fields: {', '.join(fields)})")
        try:
            setattr(a, k, _coerce(getattr(a, k), v.strip()))
        except ValueError:
            raise UserError(f"--set {kv}: bad value") from None


def _resume(args: argparse.Namespace) -> int:
    """Continue a run with the arguments it was started with; only the budget, the
    output path, the device and the progress bar may change."""
    from pathlib import Path

    from uavbridge.errors import CheckpointError
    from uavbridge.policies.algos import algo_module

    run_dir = Path(args.resume)
    try:
        saved = json.loads((run_dir / "args.json").read_text())
    except (OSError, ValueError) as e:
        saved = None
        if (run_dir / "resume.pt").is_file():  # runs from before args.json existed
            import torch
            try:
                saved = torch.load(run_dir / "resume.pt", map_location="cpu",
                                   weights_only=True)["args"]
            except Exception:
                saved = None
        if not isinstance(saved, dict):
            raise CheckpointError(f"{run_dir}: not a training run folder (args.json: "
                                  f"{getattr(e, 'strerror', None) or e})") from None
    algo = saved.get("algo", "mcddpg")  # runs from before other learners existed
    if args.algo != "mcddpg" and args.algo != algo:
        raise CheckpointError(f"{run_dir}: a {algo} run, not --algo {args.algo}")
    mod = algo_module(algo)
    from uavbridge.policies.learner import BEFORE_FIELD
    saved = {**BEFORE_FIELD, **saved}
    a = mod.Args(**{k: v for k, v in saved.items() if k in mod.ARG_FIELDS})
    a.minutes, a.env_steps = args.minutes, args.env_steps
    a.resume, a.run_dir, a.progress, a.device = str(run_dir), str(run_dir), \
        not args.no_progress, args.device
    if args.out:
        a.out = args.out
    return _report(mod.train(a), args)


def _report(summary: dict, args: argparse.Namespace) -> int:
    if args.json:
        print(json.dumps(summary))
        return 0
    be = summary["best_eval"]
    print(f"trained {summary['env_steps']:,} env-steps in {summary['wall_s'] / 60:.1f} min "
          f"({summary['episodes']:,} episodes) → {summary['out']}; logs in {summary['run_dir']}")
    if be:
        cost = f"{be['avg_step_cost']:.1f}" if be["avg_step_cost"] is not None else "n/a"
        print(f"best eval ({be['episodes']} episodes, seed {be['eval_seed']}) at "
              f"{be['env_steps']:,} env-steps: success {be['success_rate']:.3f}, "
              f"step cost {cost}")
    return 0
