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
    p.add_argument("--policy", default=policy_default,
                   help="a checkpoint (s4.pt: packaged policies/) or 'apf' (the potential-field expert)")
    p.add_argument("--mission", default="s4", help="packaged name (s1…s5) or a YAML path")
    p.add_argument("--profile", default="auto", choices=["auto", "ardupilot", "px4"])
    p.add_argument("--connect", default="udpin:127.0.0.1:14540+",
                   help="udpin:HOST:PORT+ (vehicle i on PORT+i, default), udpin:HOST:PORT (one port "
                        "for all), udpout:HOST:PORT+, or one URL per vehicle, comma-separated")
    p.add_argument("--rate", type=float, default=10.0, help="setpoint re-send rate, Hz (wall)")
    p.add_argument("--log", help="write the flight to this MCAP file")
    p.add_argument("--episodes", type=int, default=1, help="episodes to fly (only 1: a flight is one episode)")
    p.add_argument("--end", default="loiter", choices=["loiter", "rtl"], help="mode to leave the vehicles in")
    p.add_argument("--signing-key-file", help="MAVLink 2 signing key (64 hex digits or a passphrase)")
    p.add_argument("--heartbeat-timeout", type=float, default=10.0, help="seconds to wait for vehicles")
    p.add_argument("--any-mission", action="store_true",
                   help="fly a checkpoint on a mission other than the one it was trained for")
    p.add_argument("--json", action="store_true", help="print the report as one JSON object")


def fly(args: argparse.Namespace, policy: str, note: str | None = None, stop=None,
        vehicles=None) -> dict:
    """Fly one episode. ``vehicles``: an optional context manager (an in-process SITL) entered
    once the bridge is ready — policy loaded, kernels compiled — so no vehicle time passes
    while the bridge warms up (``connect`` is then read from it)."""
    from uavbridge.bridge.controller import Flight, FlyOptions
    from uavbridge.bridge.mcaplog import FlightLog
    from uavbridge.bridge.policy import make_policy
    from uavbridge.errors import UserError
    from uavbridge.mission import load_mission

    if args.episodes != 1:
        raise UserError("--episodes: a flight flies one episode (the SITL's world); run fly again "
                        "or use bench/parity.py for many")
    if not 0.5 <= args.rate <= 200:
        raise UserError(f"--rate must be in 0.5…200 Hz, got {args.rate}")
    mission = load_mission(args.mission)
    key = None
    if args.signing_key_file:
        from uavbridge.sitl.signing import load_key
        key = load_key(args.signing_key_file)
    act, label = make_policy(policy, mission, strict_mission=not args.any_mission)
    opt = FlyOptions(connect=args.connect, profile=args.profile, rate_hz=args.rate,
                     end_mode=args.end, signing_key=key, heartbeat_timeout_s=args.heartbeat_timeout)
    fl = Flight(mission, act, label, opt, stop=stop)
    if note:
        fl.notes.append(note)
    log = FlightLog(args.log) if args.log else None
    fl.log = log
    try:
        if vehicles is not None:
            with vehicles as v:
                fl.opt.connect = v.connect
                fl.on_handover = getattr(v, "on_handover", None)
                report = fl.run()
        else:
            report = fl.run()
    finally:
        if log is not None:
            log.close()
    if args.log:
        report["log"] = args.log
    return report


def run(args: argparse.Namespace) -> int:
    from uavbridge.bridge.report import format_report
    report = fly(args, args.policy)
    print(json.dumps(report) if args.json else format_report(report))
    if report.get("outcome") == "interrupted":
        print("uavbridge fly: interrupted", file=sys.stderr)
        return 130
    return 0 if report.get("success") else 1
