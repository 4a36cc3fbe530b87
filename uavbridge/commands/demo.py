"""``uavbridge demo``: start the SITL for a mission in-process (s3 by default: 3 vehicles,
a moving target, obstacles), fly its shipped policy at a speedup, write flight.mcap and
flight.png, print the report (with the SITL's fidelity and weather); exit 0 on success.

``--fidelity real`` (the default) flies the realistic SITL: ArduPlane's guided-heading
controller, roll and airspeed lags, GPS latency and noise (docs/sitl.md), in a 5 m/s west
wind with 1.5 m/s Dryden gusts (``--wind 0 --gusts 0``: calm air). The default mission is
s3 because its realistic policy, s3_real.pt, finishes it there; in wind the shipped s4 and
s5 policies mostly time out (policies/README.md "In the realistic world"). ``--fidelity env`` flies the env's own
step, the deterministic twin of ``eval``, in calm air. Either way the flight is lockstepped (the
SITL's time stands at every decision), so it is the same flight at any speedup and load."""

from __future__ import annotations

import argparse
import json


DEMO_WIND = (5.0, 1.5)
"""The realistic demo's weather: mean wind and gusts, m/s (``bench/reality_gap.py``'s
``real-wind5``)."""


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser("demo", help="SITL + fly + log + picture, in one command", description=__doc__)
    p.add_argument("--mission", default="s3")
    p.add_argument("--policy", default=None, help="default: the shipped <mission>.pt (with "
                   "--fidelity real its <mission>_real.pt if shipped), else apf")
    p.add_argument("--profile", default="ardupilot", choices=["ardupilot", "px4"])
    p.add_argument("--speedup", type=float, default=20.0)
    p.add_argument("--seed", type=int, default=None, help="world seed (default: the mission's)")
    p.add_argument("--log", default="flight.mcap")
    p.add_argument("--png", default="flight.png")
    p.add_argument("--fidelity", default="real", choices=["env", "real"],
                   help="real: the realistic SITL (default); env: the env's step")
    p.add_argument("--wind", type=float, default=None,
                   help=f"m/s, with --fidelity real (default {DEMO_WIND[0]:g}; 0: calm)")
    p.add_argument("--wind-dir", type=float, default=270.0, help="deg, where it blows from")
    p.add_argument("--gusts", type=float, default=None,
                   help=f"m/s, Dryden gust intensity (default {DEMO_WIND[1]:g})")
    p.add_argument("--json", action="store_true")
    p.add_argument("--live", type=int, nargs="?", const=8765, default=None, metavar="PORT",
                   help="serve the flight live over the Foxglove WebSocket protocol (as fly)")
    return p


def run(args: argparse.Namespace) -> int:
    from uavbridge.bridge.policy import default_policy
    from uavbridge.bridge.replay import render
    from uavbridge.bridge.report import format_report
    from uavbridge.sitl.thread import SitlThread
    from uavbridge.commands.fly import fly
    from uavbridge.errors import UserError
    from uavbridge.mission import load_mission

    if not 0 < args.speedup <= 100:
        raise UserError(f"--speedup must be in (0, 100], got {args.speedup}")
    mission = load_mission(args.mission)
    note = None
    policy = args.policy
    if policy is None:
        policy, note = default_policy(mission, realistic=args.fidelity == "real")
    weather = {}
    if args.fidelity == "real":
        weather = dict(wind=DEMO_WIND[0] if args.wind is None else args.wind,
                       wind_dir=args.wind_dir,
                       gusts=DEMO_WIND[1] if args.gusts is None else args.gusts)
    elif args.wind or args.gusts:
        raise UserError("--wind / --gusts need --fidelity real (the env twin flies in calm air)")
    st = SitlThread(n=mission.uav.count, mission=args.mission, profile=args.profile,
                    speedup=args.speedup, seed=args.seed, handshake_speedup=1.0,
                    fidelity=args.fidelity, **weather)
    # The SITL's scenario reset starts the episode at the env's own initial state (episode
    # 0 of `eval --seed S`) and holds the world until every vehicle is handed over; without
    # it the first vehicles airborne fly on while the others arm and take off.
    seed = mission.seed if args.seed is None else args.seed
    fa = argparse.Namespace(mission=args.mission, profile="auto", connect=st.connect, rate=10.0,
                            log=args.log, episodes=1, seed=seed, end="loiter",
                            signing_key_file=None, heartbeat_timeout=10.0, any_mission=False,
                            live=args.live, live_host="127.0.0.1")
    out = fly(fa, policy, note=note, vehicles=st)
    report = out["reports"][0]
    render(args.log, args.png)
    report["png"] = args.png
    report["sitl"] = sitl = st.sitl.phys.describe()
    if args.json:
        print(json.dumps(report))
    else:
        print(format_report(report))
        print(f"  SITL           fidelity {sitl['fidelity']} ({sitl['model']}) · {sitl['weather']}")
        print(f"  wrote {args.log} and {args.png}")
    return 0 if report.get("success") else 1
