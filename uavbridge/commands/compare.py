"""``uavbridge compare``: train every (mission, algo, seed) cell at one env-step budget,
evaluate each on the same held-out episodes, and write the Table V analogue, learning
curves, the β ablation and the time to the paper's success (``docs/results.md``).

Cells run on Ray (``--backend ray``; local in-process instance, or ``--ray-address`` to
join a cluster) or in local processes (``--backend local``); ``auto`` takes Ray when it is
installed (``pip install 'uavbridge[sweep]'``).
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

from uavbridge.errors import UserError
from uavbridge.seeds import HELD_OUT_SEED, TRAIN_EVAL_SEED_OFFSET

DEFAULT_BETAS = "ddp,0.3,0.5,0.7,0,1"


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    from uavbridge.policies.algos import ALGOS
    p = sub.add_parser("compare", help="train and evaluate every mission × algo × seed at one "
                       "budget, env-steps or minutes (Ray or local processes); Table V, "
                       "curves, ablations")
    p.add_argument("--missions", default="s3,s4,s5", help="comma-separated (default s3,s4,s5)")
    p.add_argument("--algos", default=",".join(ALGOS),
                   help=f"comma-separated, from: {', '.join(ALGOS)} (default: all)")
    p.add_argument("--seeds", default="3", help="a count N (seeds 0…N−1) or a list '0,4,5'")
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--env-steps", type=int, help="env-step budget of every cell")
    g.add_argument("--minutes", type=float, help="wall-clock budget of every cell (its "
                   "training, periodic evaluations included, on --threads threads): the "
                   "equal-time comparison")
    p.add_argument("--out", default="docs/results", help="sweep folder (default docs/results)")
    p.add_argument("--eval-episodes", type=int, default=500,
                   help="held-out episodes per cell after training (default 500)")
    p.add_argument("--eval-seed", type=int, default=HELD_OUT_SEED,
                   help=f"env seed of the held-out episodes (default {HELD_OUT_SEED}, as `eval`)")
    p.add_argument("--eval-every", type=float, default=None, metavar="S", dest="eval_every_s",
                   help="seconds between periodic evaluations while training (the learning "
                   "curves; default: the learner's)")
    b = p.add_mutually_exclusive_group()
    b.add_argument("--betas", help="MCDDPG β₁ ablation variants, e.g. 'ddp,0.3,0.5,0.7,0,1' "
                   "(0 = no Critic1, 1 = no Critic2)")
    b.add_argument("--ablations", action="store_true", help=f"--betas {DEFAULT_BETAS}")
    p.add_argument("--critic2", metavar="FORMS", help="MCDDPG Critic2 ablation variants, e.g. "
                   "'arima,lstm' (the paper's Fig. 12–13: a statistical or recurrent Critic2 "
                   "in place of the field model; docs/mcddpg.md)")
    p.add_argument("--ablation-missions", default="s3,s4", help="missions of the β and "
                   "Critic2 ablations (default s3,s4)")
    p.add_argument("--set", action="append", default=[], metavar="[MISSION:][ALGO.]FIELD=VALUE",
                   help="override a learner's Args field: 'mcddpg.nstep=5' for one algo, "
                   "'envs=128' for every algo of the sweep, 's4:mcddpg.critic2=velocity' "
                   "on one mission only (repeatable)")
    p.add_argument("--backend", choices=["auto", "ray", "local"], default="auto",
                   help="ray: one Ray task per cell; local: one process per cell; auto "
                   "(default): ray if installed")
    p.add_argument("--workers", type=int, default=None,
                   help="cells at a time (default: CPU count / --threads; with "
                   "--ray-address: as many as the cluster schedules)")
    p.add_argument("--ray-address", help="join this Ray cluster (ray.init(address=…)) instead "
                   "of starting a local instance; implies --backend ray")
    p.add_argument("--device", default="cpu", help="torch device of every cell: cpu or cuda")
    p.add_argument("--threads", type=int, default=1, help="CPU threads per cell (its Ray "
                   "num_cpus; default 1)")
    p.add_argument("--gpus-per-cell", type=float, default=1.0, help="with --device cuda: the "
                   "Ray num_gpus of a cell (0.25: four cells share a GPU; default 1)")
    p.add_argument("--rerun", action="store_true", help="train again cells already done in "
                   "--out (default: skip them)")
    p.add_argument("--dry-run", action="store_true", help="list the cells and exit")
    p.add_argument("--report-only", action="store_true", help="train nothing: write the "
                   "report of the cells already done (a sweep that runs over several days)")
    return p


def _names(text: str, what: str) -> list[str]:
    out = [x.strip() for x in text.split(",") if x.strip()]
    if not out:
        raise UserError(f"--{what}: empty")
    if len(set(out)) != len(out):
        raise UserError(f"--{what} {text}: a name is given twice")
    return out


def _seeds(text: str) -> list[int]:
    try:
        if "," not in text:
            n = int(text)
            if n < 1:
                raise UserError(f"--seeds {text}: need at least one seed")
            return list(range(n))
        seeds = [int(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise UserError(f"--seeds {text}: a count or a comma-separated list of seeds") from None
    if not seeds or len(set(seeds)) != len(seeds) or min(seeds) < 0:
        raise UserError(f"--seeds {text}: need distinct seeds ≥ 0")
    return seeds


def _betas(text: str) -> list[str]:
    out = []
    for b in _names(text, "betas"):
        if b == "ddp":
            out.append(b)
            continue
        try:
            v = float(b)
        except ValueError:
            raise UserError(f"--betas: '{b}' is neither 'ddp' nor a number") from None
        if not 0.0 <= v <= 1.0:
            raise UserError(f"--betas: {b} is outside [0, 1]")
        out.append(format(v, "g"))
    return out


def _critic2s(text: str) -> list[str]:
    from uavbridge.policies.mcddpg import CRITIC2_CHOICES
    out = _names(text, "critic2")
    bad = [c for c in out if c not in CRITIC2_CHOICES]
    if bad:
        raise UserError(f"--critic2: unknown {', '.join(bad)} (choose from "
                        f"{', '.join(CRITIC2_CHOICES)})")
    return out


def _split_sets(sets: list[str], algos: list[str], fields: dict[str, list[str]],
                missions: list[str]) -> dict[str, list[tuple[str | None, str]]]:
    """``[MISSION:][ALGO.]FIELD=VALUE`` → (mission or None, ``FIELD=VALUE``) per algo: with
    ALGO for that algo, without for every algo of the sweep; with MISSION on that mission
    only (e.g. ``s4:mcddpg.critic2=velocity``, as the shipped s4 recipe)."""
    from uavbridge.policies.sweep import SWEEP_FIELDS
    per: dict[str, list[tuple[str | None, str]]] = {a: [] for a in fields}
    for kv in sets:
        key, eq, val = kv.partition("=")
        mission, colon, key = key.strip().rpartition(":")
        algo, dot, field = key.strip().rpartition(".")
        field = field.strip().replace("-", "_")
        if not eq:
            raise UserError(f"--set {kv}: expected [MISSION:][ALGO.]FIELD=VALUE")
        if colon and mission not in missions:
            raise UserError(f"--set {kv}: '{mission}' is not a mission of this sweep")
        if field in SWEEP_FIELDS:
            raise UserError(f"--set {kv}: compare sets {field} itself (see --missions, "
                            "--seeds, --env-steps, --out, --device, --threads)")
        if dot:
            if algo not in fields:
                raise UserError(f"--set {kv}: '{algo}' is not an algo of this sweep")
            targets = [algo]
        else:
            targets = list(algos)
            lacking = [a for a in algos if field not in fields[a]]
            if lacking:
                raise UserError(f"--set {kv}: {', '.join(lacking)} has no field '{field}' "
                                f"(write ALGO.{field}=… for the algos that have it)")
        for a in targets:
            per[a].append((mission if colon else None, f"{field}={val.strip()}"))
    return per


def build_plan(args: argparse.Namespace) -> tuple[dict, list[dict]]:
    """The sweep's plan (what the report groups by) and its cell specs."""
    from uavbridge.commands.train import apply_sets
    from uavbridge.mission import MISSIONS_DIR, load_mission, resolve_mission_path
    from uavbridge.policies.algos import ALGOS, algo_module
    from uavbridge.policies.sweep import make_spec

    if args.env_steps is not None and args.env_steps < 1:
        raise UserError(f"--env-steps must be ≥ 1, got {args.env_steps}")
    if args.minutes is not None and not args.minutes > 0:
        raise UserError(f"--minutes must be > 0, got {args.minutes:g}")
    if args.eval_episodes < 1:
        raise UserError(f"--eval-episodes must be ≥ 1, got {args.eval_episodes}")
    if args.threads < 1:
        raise UserError(f"--threads must be ≥ 1, got {args.threads}")
    algos = _names(args.algos, "algos")
    bad = [a for a in algos if a not in ALGOS]
    if bad:
        raise UserError(f"--algos: unknown {', '.join(bad)} (choose from {', '.join(ALGOS)})")
    seeds = _seeds(args.seeds)
    if args.eval_seed < 0 or args.eval_seed in seeds:
        raise UserError(f"--eval-seed {args.eval_seed}: must be ≥ 0 and not a training seed "
                        f"({', '.join(map(str, seeds))}): the held-out episodes would be "
                        "trained on")
    if args.eval_seed - TRAIN_EVAL_SEED_OFFSET in seeds:
        raise UserError(f"--eval-seed {args.eval_seed}: the periodic evaluation of seed "
                        f"{args.eval_seed - TRAIN_EVAL_SEED_OFFSET} picks its checkpoint on those "
                        "episodes; choose another")
    betas = _betas(DEFAULT_BETAS if args.ablations else args.betas) \
        if (args.ablations or args.betas) else []
    critic2s = _critic2s(args.critic2) if args.critic2 else []
    missions = _names(args.missions, "missions")
    abl_missions = (_names(args.ablation_missions, "ablation-missions")
                    if betas or critic2s else [])
    mnames, marg, mhash = {}, {}, {}
    for m in dict.fromkeys(missions + abl_missions):
        mi = load_mission(m)  # a bad name fails here, before any training
        mnames[m], mhash[m] = mi.name, mi.content_hash
        p = resolve_mission_path(m)  # a YAML path made absolute: workers run elsewhere
        marg[m] = m if p.parent == MISSIONS_DIR else str(p.resolve())
    if len(set(mnames.values())) != len(mnames):
        raise UserError("two missions of the sweep have the same name")
    used = list(dict.fromkeys(algos + (["mcddpg"] if betas or critic2s else [])))
    mods = {a: algo_module(a) for a in used}
    sets = _split_sets(args.set, used, {a: list(mods[a].ARG_FIELDS) for a in used},
                       list(mnames.values()))

    def make_args(algo: str, mission: str, seed: int, beta: str | None,
                  critic2: str | None = None):
        mod = mods[algo]
        common = dict(mission=marg[mission], seed=seed, env_steps=args.env_steps,
                      minutes=args.minutes,
                      device=args.device, threads=args.threads, progress=False)
        if args.eval_every_s is not None:
            common["eval_every_s"] = args.eval_every_s
        a = mod.Args(**{k: v for k, v in common.items() if k in mod.ARG_FIELDS})
        apply_sets(a, mod.ARG_FIELDS, [kv for only, kv in sets[algo]
                                       if only in (None, mnames[mission])])
        if beta is not None:
            a.beta = beta
        if critic2 is not None:
            a.critic2 = critic2
        if hasattr(a, "beta_value"):
            a.beta_value()  # a bad --set mcddpg.beta fails now, not in every cell
        return a

    out = Path(args.out)
    specs: dict[str, dict] = {}
    by_args: dict[str, str] = {}

    def add(algo: str, m: str, seed: int, beta: str | None, critic2: str | None = None) -> str:
        a = make_args(algo, m, seed, beta, critic2)
        spec = make_spec(out, mnames[m], mhash[m], algo, seed, a, args.eval_episodes,
                         args.eval_seed, beta, critic2)
        key = json.dumps([algo, {k: v for k, v in spec["args"].items()
                                 if k not in ("out", "run_dir")}], sort_keys=True)
        if key in by_args:  # e.g. the β = ddp variant is the main MCDDPG cell
            return by_args[key]
        by_args[key] = spec["cell"]
        specs[spec["cell"]] = spec
        return spec["cell"]

    main = {mnames[m]: {a: [add(a, m, s, None) for s in seeds] for a in algos} for m in missions}
    ablation = {mnames[m]: {b: [add("mcddpg", m, s, b) for s in seeds] for b in betas}
                for m in abl_missions if betas}
    main_c2 = {m: make_args("mcddpg", m, seeds[0], None).critic2 for m in abl_missions}
    c2_abl = {mnames[m]: {c: [add("mcddpg", m, s, None, None if c == main_c2[m] else c)
                              for s in seeds] for c in dict.fromkeys([main_c2[m], *critic2s])}
              for m in abl_missions if critic2s}
    plan = {"missions": [mnames[m] for m in missions], "algos": algos, "seeds": seeds,
            "env_steps": args.env_steps, "minutes": args.minutes,
            "eval_episodes": args.eval_episodes,
            "eval_seed": args.eval_seed, "device": args.device,
            "settings": [f"{only + ':' if only else ''}{a}.{kv}" for a in used
                         for only, kv in sets[a]],
            "cells": list(specs), "main": main, "ablation": ablation,
            "ablation_missions": [mnames[m] for m in abl_missions], "betas": betas,
            "critic2_ablation": c2_abl}
    return plan, list(specs.values())


def _backend(args: argparse.Namespace) -> str:
    from uavbridge.policies.sweep import check_reachable, ray_available
    if args.ray_address and args.backend == "local":
        raise UserError("--ray-address needs the ray backend, not --backend local")
    want = "ray" if args.ray_address else args.backend
    if want == "auto":
        return "ray" if ray_available() else "local"
    if want == "ray" and not ray_available():
        raise UserError("--backend ray: ray is not installed (pip install 'uavbridge[sweep]')")
    if args.ray_address and not args.dry_run:
        check_reachable(args.ray_address)  # ray.init would retry for minutes
    return want


def _lock(out: Path):
    """One sweep per folder at a time: a second would train the same cells again."""
    import fcntl
    try:
        out.mkdir(parents=True, exist_ok=True)
        fh = (out / ".lock").open("w")
    except OSError as e:
        raise UserError(f"--out {out}: cannot write there ({e.strerror})") from None
    try:
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        raise UserError(f"--out {out}: another compare is running on this folder") from None
    return fh


def _fmt_result(res: dict) -> str:
    if res.get("status") != "ok":
        return f"FAILED: {res.get('error', '?')}" + (" (traceback: results.json)"
                                                      if res.get("traceback") else "")
    h = res["heldout"]
    cost = "n/a" if h["avg_step_cost"] is None else f"{h['avg_step_cost']:.1f}"
    mins = (res["train_wall_s"] + res["eval_wall_s"]) / 60
    return f"success {h['success_rate']:.3f}  step cost {cost:>5}  {mins:5.1f} min"


def run(args: argparse.Namespace) -> int:
    backend = _backend(args)
    workers = args.workers or max(1, len(os.sched_getaffinity(0)) // max(1, args.threads))
    if workers < 1:
        raise UserError(f"--workers must be ≥ 1, got {workers}")
    if args.device.startswith("cuda") and not args.ray_address:
        import torch
        if not torch.cuda.is_available():
            raise UserError(f"--device {args.device}: no CUDA device on this machine")
    plan, specs = build_plan(args)
    out = Path(args.out)
    if args.report_only and (args.rerun or args.dry_run):
        raise UserError("--report-only trains nothing: not with --rerun or --dry-run")
    # --report-only takes no lock: it reads what a running sweep has finished so far
    lock = None if args.dry_run or args.report_only else _lock(out)
    try:
        return _sweep(args, plan, specs, backend, workers, out)
    finally:
        if lock is not None:  # nothing of the lock left in a folder one may commit
            (out / ".lock").unlink(missing_ok=True)
            lock.close()


def _sweep(args: argparse.Namespace, plan: dict, specs: list[dict], backend: str,
           workers: int, out: Path) -> int:
    from uavbridge.policies.sweep import reevaluate, run_local, run_ray
    from uavbridge.policies.sweep_store import record, result_path, stored_result, write_json
    from uavbridge.policies.sweep_report import budget_text, write_report

    results: dict[str, dict] = {}
    todo = []
    for spec in specs:
        try:
            res = None if args.rerun else stored_result(spec)
        except ValueError as e:
            raise UserError(f"{e}: use another --out, or --rerun to train it again") from None
        if res is None:
            todo.append(spec)
            if args.rerun and not args.dry_run:
                result_path(spec).unlink(missing_ok=True)  # replaced, not kept if it fails
        else:
            results[spec["cell"]] = res
    stale = [s for s in specs if results.get(s["cell"], {}).get("stale_eval")]
    width = max(len(s["cell"]) for s in specs)
    n = len(specs)

    def count(k: int, what: str) -> str:
        return f"{k} {what if k != 1 else what[:-1]}"
    print(f"compare: {count(n, 'cells')} ("
          + " × ".join(count(len(plan[w]), w) for w in ("missions", "algos", "seeds"))
          + "".join(
              f", {what} ablation on {','.join(plan['ablation_missions'])}"
              for what, on in (("β", plan["betas"]), ("Critic2", plan["critic2_ablation"]))
              if on) + f") at "
          f"{budget_text(plan)}; {n - len(todo)} done before"
          + (f" ({len(stale)} to evaluate again: their evaluation changed)" if stale else "")
          + f", {len(todo)} to run"
          + ("" if not todo else f" on the Ray cluster at {args.ray_address}" if args.ray_address
             else f" on {backend} ({workers} at a time)"), flush=True)
    if args.dry_run:
        for s in specs:
            state = ("to evaluate again" if s in stale else "done" if s["cell"] in results
                     else "to run")
            print(f"  {s['cell']:<{width}}  {state}")
        return 0
    if args.report_only and not results:
        raise UserError(f"--report-only: no finished cell of this plan in {out}/cells")
    write_json(out / "plan.json", plan)
    failed: list[str] = []
    for spec in stale:  # minutes at most: the held-out episodes, no training
        res = results[spec["cell"]] = reevaluate(spec, results[spec["cell"]])
        record(spec, res)
        if res.get("status") != "ok":
            failed.append(spec["cell"])
        print(f"[evaluated again] {spec['cell']:<{width}}  {_fmt_result(res)}", flush=True)
    if args.report_only:
        write_report(out, plan, results)
        print(f"compare: report of {len(results)}/{n} cells → {out}/table.md", flush=True)
        return 1 if failed else 0
    t0 = time.perf_counter()

    def on_done(spec: dict, res: dict) -> None:
        results[spec["cell"]] = res
        record(spec, res)
        if res.get("status") != "ok":
            failed.append(spec["cell"])
        k = len(results)
        print(f"[{k:>{len(str(n))}}/{n}] {spec['cell']:<{width}}  {_fmt_result(res)}",
              flush=True)

    if todo:
        import signal

        def _term(signum, frame):  # a scheduler's SIGTERM stops the sweep as Ctrl-C does
            raise KeyboardInterrupt
        old_term = signal.signal(signal.SIGTERM, _term)
        try:
            if backend == "ray":
                run_ray(todo, workers, on_done, address=args.ray_address, threads=args.threads,
                        gpus_per_cell=args.gpus_per_cell if args.device.startswith("cuda")
                        else 0.0)
            else:
                run_local(todo, workers, on_done)
        finally:
            signal.signal(signal.SIGTERM, old_term)
            if results:
                write_report(out, plan, results)
    else:
        write_report(out, plan, results)
    mins = (time.perf_counter() - t0) / 60
    ok = sum(r.get("status") == "ok" for r in results.values())
    print(f"compare: {ok}/{n} cells ok, {len(failed)} failed, {mins:.1f} min → {out}/table.md, "
          f"results.json, curves_*.png" + (", ablation.md, ablation_*.png" if plan["betas"]
                                           else "")
          + (", critic2.md, critic2_*.png" if plan["critic2_ablation"] else ""))
    for c in failed:
        print(f"  failed: {c}: {results[c].get('error')}")
    return 1 if failed else 0
