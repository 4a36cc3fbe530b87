"""``uavbridge sitl``: N simulated fixed-wing vehicles speaking MAVLink 2 over UDP."""

from __future__ import annotations

import argparse
import signal
import sys
import threading


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser("sitl", help="simulate N vehicles over MAVLink (QGC, MAVProxy, MAVSDK)",
                       description=__doc__)
    p.add_argument("--n", type=int, default=6, help="number of vehicles (sysids 1…N)")
    p.add_argument("--mission", default="s4", help="packaged name (s1…s5) or a YAML path")
    p.add_argument("--profile", default="ardupilot", choices=["ardupilot", "px4"])
    p.add_argument("--speedup", type=float, default=1.0, help="sim seconds per wall second")
    p.add_argument("--seed", type=int, default=None, help="world seed (default: the mission's)")
    p.add_argument("--bind", default="127.0.0.1", help="address to bind and send on")
    p.add_argument("--gcs-port", type=int, default=14550, help="all vehicles stream here (0: off)")
    p.add_argument("--api-port-base", type=int, default=14540,
                   help="vehicle i also streams to this + i, PX4's offboard API ports (0: off)")
    p.add_argument("--port-base", type=int, default=18570,
                   help="vehicle i listens on this + i (0: ephemeral ports)")
    p.add_argument("--tracker-port", type=int, default=18569, help="target tracker's port (0: ephemeral)")
    p.add_argument("--tracker-sysid", type=int, default=None, help="default 200 (N+1 when N ≥ 200)")
    p.add_argument("--start", default="ground", choices=["ground", "air"],
                   help="ground: disarmed at the spawn points; air: armed and loitering at cruise")
    p.add_argument("--signing-key-file", help="MAVLink 2 signing key (64 hex digits or a passphrase)")
    p.add_argument("--log", help="write vehicle and target states to this MCAP file")
    p.add_argument("--duration", type=float, default=None, help="stop after this many sim seconds")
    p.add_argument("--quiet", action="store_true", help="no endpoint table at start")
    p.add_argument("--fidelity", default="real", choices=["real", "env"],
                   help="real: autopilot guidance, airframe lags, wind, sensor latency and "
                        "noise (default); env: the env's step, the deterministic twin of eval")
    p.add_argument("--model", default="kinematic",
                   help="airframe under --fidelity real: kinematic (default) or jsbsim")
    p.add_argument("--wind", type=float, default=None, metavar="M_S",
                   help="mean wind speed, m/s (overrides the mission's world.wind)")
    p.add_argument("--wind-dir", type=float, default=None, metavar="DEG",
                   help="where the wind blows from, deg clockwise from north (270: a west wind)")
    p.add_argument("--gusts", type=float, default=None, metavar="M_S",
                   help="Dryden gust intensity, m/s (about 1.2 light, 2.4 moderate)")
    p.add_argument("--live", type=int, nargs="?", const=8765, default=None, metavar="PORT",
                   help="serve vehicle and target positions over the Foxglove WebSocket protocol "
                        "(default port 8765, on --bind)")
    return p


def run(args: argparse.Namespace) -> int:
    from uavbridge.sitl.options import SitlOptions
    from uavbridge.sitl.server import Sitl
    from uavbridge.mavlink.signing import load_key

    key = load_key(args.signing_key_file) if args.signing_key_file else None
    opt = SitlOptions(n=args.n, mission=args.mission, profile=args.profile, speedup=args.speedup,
                      seed=args.seed, bind=args.bind, gcs_port=args.gcs_port,
                      api_port_base=args.api_port_base, local_port_base=args.port_base,
                      tracker_port=args.tracker_port, tracker_sysid=args.tracker_sysid,
                      live=args.live, live_host=args.bind,
                      signing_key=key, start=args.start, log=args.log, quiet=args.quiet,
                      fidelity=args.fidelity, model=args.model, wind=args.wind,
                      wind_dir=args.wind_dir, gusts=args.gusts)
    sitl = Sitl(opt)
    sitl.open()
    if sitl.live_port is not None:
        print(f"sitl: live view on ws://{args.bind}:{sitl.live_port} (Foxglove)", file=sys.stderr)
    stop = threading.Event()

    def on_signal(signum, frame):  # SIGTERM stops like Ctrl-C
        stop.set()

    old = signal.signal(signal.SIGTERM, on_signal)
    try:
        if not args.quiet:
            print(sitl.table(), flush=True)
        try:
            sitl.run(stop, max_sim_s=args.duration)
        except KeyboardInterrupt:
            pass
        c = sitl.counters
        print(f"sitl: stopped at sim t={sitl.clock.sim_time:.1f}s · rx {c['rx_frames']} frames · "
              f"tx {c['tx_frames']} · rejected {sum(v for k, v in c.items() if k.startswith('rx_') and k not in ('rx_frames', 'rx_datagrams'))}",
              file=sys.stderr)
    finally:
        signal.signal(signal.SIGTERM, old)
        sitl.close()
    return 0
