"""``uavbridge fly``: fly a policy over MAVLink against N vehicles (SITL or real)."""

from __future__ import annotations

import argparse
import json
import sys


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser("fly", help="fly a policy over MAVLink (GUIDED / OFFBOARD)", description=__doc__)
    add_fly_args(p)
    return p


def add_fly_args(p: argparse.ArgumentParser, policy_default: str | None = "apf") -> None:
    from uavbridge.commands.episodes import add_lead_arg, add_shield_arg, add_speed_arg
    p.add_argument("--policy", default=policy_default,
                   help="a checkpoint (s4.pt: packaged policies/) or 'apf' (the potential-field expert)")
    p.add_argument("--mission", default="s4", help="packaged name (s1…s5) or a YAML path")
    p.add_argument("--profile", default="auto", choices=["auto", "ardupilot", "px4"])
    p.add_argument("--connect", default="udpin:127.0.0.1:14540+",
                   help="udpin:HOST:PORT+ (vehicle i on PORT+i, default), udpin:HOST:PORT (one port "
                        "for all), udpout:HOST:PORT+, or one URL per vehicle, comma-separated")
    p.add_argument("--rate", type=float, default=10.0, help="setpoint re-send rate, Hz (wall)")
    p.add_argument("--log", help="write the flight to this MCAP file")
    p.add_argument("--episodes", type=int, default=1,
                   help="episodes to fly back to back (> 1 needs `uavbridge sitl`: its scenario "
                        "reset re-draws each episode's world); the set of `eval --episodes N --seed S`")
    p.add_argument("--seed", type=int, default=None,
                   help="episode-set seed as in `eval --seed` (SITL only; default with --episodes > 1: "
                        "eval's default; with one episode and no --seed: the SITL's own world)")
    p.add_argument("--end", default="loiter", choices=["loiter", "rtl"], help="mode to leave the vehicles in")
    p.add_argument("--signing-key-file", help="MAVLink 2 signing key (64 hex digits or a passphrase)")
    p.add_argument("--heartbeat-timeout", type=float, default=10.0, help="seconds to wait for vehicles")
    p.add_argument("--no-lockstep", action="store_true",
                   help="with --seed (uavbridge sitl): do not hold the SITL's clock at each decision "
                        "(free-running decisions: setpoints act after the link's latency × speedup)")
    p.add_argument("--any-mission", action="store_true",
                   help="fly a checkpoint on a mission other than the one it was trained for")
    p.add_argument("--json", action="store_true", help="print the report as one JSON object")
    add_shield_arg(p)
    add_lead_arg(p)
    add_speed_arg(p)
    p.add_argument("--live", type=int, nargs="?", const=8765, default=None, metavar="PORT",
                   help="serve the flight live over the Foxglove WebSocket protocol (default "
                        "port 8765, on --live-host)")
    p.add_argument("--live-host", default="127.0.0.1", help="address --live binds (loopback)")


def fly(args: argparse.Namespace, policy: str, note: str | None = None, stop=None,
        vehicles=None) -> dict:
    """Fly ``args.episodes`` episodes; → the report of the one episode, or with several
    (or ``--seed``) ``{"summary": …, "reports": [one per episode]}``. ``vehicles``: an
    optional context manager (an in-process SITL) entered once the bridge is ready —
    policy loaded, kernels compiled — so no vehicle time passes while the bridge warms up
    (``connect`` is then read from it)."""
    from uavbridge.bridge.policy import make_policy
    from uavbridge.commands.episodes import lead_of, shield_on
    from uavbridge.errors import UserError
    from uavbridge.mission import load_mission
    from uavbridge.seeds import HELD_OUT_SEED

    seed = getattr(args, "seed", None)
    if args.episodes < 1:
        raise UserError(f"--episodes must be ≥ 1, got {args.episodes}")
    if seed is not None and not 0 <= seed < 2**24:
        raise UserError(f"--seed must be in 0…16777215 (a MAVLink float parameter), got {seed}")
    if args.episodes >= 2**24:
        raise UserError(f"--episodes must be below 16777216, got {args.episodes}")
    if not 0.5 <= args.rate <= 200:
        raise UserError(f"--rate must be in 0.5…200 Hz, got {args.rate}")
    if not hasattr(args, "shield"):
        args.shield = "on"
    shield = shield_on(args)
    lead = lead_of(args)
    mission = load_mission(args.mission)
    key = None
    if args.signing_key_file:
        from uavbridge.mavlink.signing import load_key
        key = load_key(args.signing_key_file)
    act, label = make_policy(policy, mission, strict_mission=not args.any_mission)
    many = args.episodes > 1 or seed is not None
    if many and seed is None:
        seed = HELD_OUT_SEED
    reports: list[dict] = []

    def one(connect: str, i: int, on_handover, truth=None) -> dict:
        from uavbridge.bridge.controller import Flight, FlyOptions
        from uavbridge.bridge.mcaplog import FlightLog
        opt = FlyOptions(connect=connect, profile=args.profile, rate_hz=args.rate,
                         end_mode=args.end, signing_key=key, heartbeat_timeout_s=args.heartbeat_timeout,
                         scenario=(i, args.episodes, seed) if many else None,
                         lockstep=not getattr(args, "no_lockstep", False), shield=shield,
                         lead=lead, speed=getattr(args, "speed", None) or "ground", truth=truth)
        fl = Flight(mission, act, label, opt, stop=stop)
        fl.on_handover = on_handover
        if note:
            fl.notes.append(note)
        path = episode_log_path(args.log, i, args.episodes)
        fl.log = FlightLog(path) if path else None
        if live is not None:
            from uavbridge.bridge.live import LiveLog
            fl.log = LiveLog(live, fl.log, mission)
        try:
            r = fl.run()
        finally:
            if fl.log is not None:
                fl.log.close()
        if path:
            r["log"] = path
        if many:
            r["episode"] = i
            r["seed"] = seed
        return r

    def all_episodes(connect: str, on_handover=None, truth=None) -> None:
        for i in range(args.episodes):
            reports.append(one(connect, i, on_handover if i == 0 else None, truth))
            if reports[-1].get("outcome") == "interrupted":
                break

    live = None
    if getattr(args, "live", None) is not None:  # before the vehicles: a taken port fails first
        from uavbridge.bridge.live import LiveServer
        live = LiveServer(args.live, args.live_host)
        print(f"uavbridge: live view on ws://{live.host}:{live.port} (Foxglove)", file=sys.stderr)
    try:
        if vehicles is not None:
            with vehicles as v:
                # a harness's in-process SITL: judge each step on its truth, as eval does
                judge = getattr(args, "judge", None)
                truth = getattr(v, "truth_at", None) if judge == "truth" else None
                all_episodes(v.connect, getattr(v, "on_handover", None), truth)
        else:
            all_episodes(args.connect)
    finally:
        if live is not None:
            live.close()
    if not many:
        return reports[0]
    return {"summary": summarize(reports, mission.name, label, seed, args.episodes,
                                 mission.world.metres_per_unit),
            "reports": reports}


def episode_log_path(log: str | None, i: int, episodes: int) -> str | None:
    """``flight.mcap`` for one episode; ``flight.ep<i>.mcap`` for each of several."""
    if not log or episodes == 1:
        return log
    from pathlib import Path
    p = Path(log)
    return str(p.with_name(f"{p.stem}.ep{i}{p.suffix or '.mcap'}"))


# a flight report's shield counts (control_loop.ControlLoop), summed over episodes
_SHIELD_SUMS = ("shield_decisions", "shield_interventions", "shield_dpsi_sum", "shield_dv_sum")


def summarize(reports: list[dict], mission: str, label: str, seed: int, episodes: int,
              metres_per_unit: float) -> dict:
    """The ``eval`` figures (``EvalResult``) over the episodes flown."""
    from uavbridge.sim.rollout import EvalResult, shield_figures, wilson
    n = len(reports)
    outs = [r.get("outcome") for r in reports]
    k = outs.count("success")
    steps = [r.get("steps") or 0 for r in reports]
    res = EvalResult(
        episodes=n, success_rate=k / n, success_ci95=wilson(k, n),
        avg_step_cost=(sum(s for s, o in zip(steps, outs) if o == "success") / k) if k else None,
        mean_steps=sum(steps) / n, collision_rate=outs.count("collision") / n,
        out_of_bounds_rate=outs.count("out_of_bounds") / n, timeout_rate=outs.count("timeout") / n,
        shield=all(r.get("shield", True) for r in reports),
        **shield_figures(*(sum(r.get(f, 0) for r in reports) for f in _SHIELD_SUMS),
                         metres_per_unit))
    return {"mission": mission, "policy": label, "seed": seed, "episodes_asked": episodes,
            "outcomes": outs, **res.summary()}


def summary_text(sm: dict) -> str:
    """``eval``'s report text for a fly summary."""
    import dataclasses

    from uavbridge.sim.rollout import EvalResult
    res = EvalResult(**{f.name: sm[f.name] for f in dataclasses.fields(EvalResult)
                        if f.name != "trajectory"})
    return res.text(f"{sm['mission']} · {sm['policy']} · fly · {sm['episodes']} episodes · seed {sm['seed']}")


def run(args: argparse.Namespace) -> int:
    from uavbridge.bridge.report import format_report
    out = fly(args, args.policy)
    reports = out["reports"] if "summary" in out else [out]
    if "summary" in out:
        sm = out["summary"]
        if args.json:
            print(json.dumps(out))
        else:
            for r in reports:
                print(f"episode {r['episode']} of {sm['episodes_asked']} (seed {sm['seed']})")
                print(format_report(r))
            print(summary_text(sm))
    else:
        print(json.dumps(out) if args.json else format_report(out))
    if reports[-1].get("outcome") == "interrupted":
        print("uavbridge fly: interrupted", file=sys.stderr)
        return 130
    if "summary" in out:  # a measurement, as eval: every episode flown to its end
        return 0
    return 0 if out.get("success") else 1
