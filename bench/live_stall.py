"""Control-loop latency of ``fly`` with the live view: no server, a reading client, and a
stalled client (subscribed to every channel, then reading nothing).

    .venv/bin/python bench/live_stall.py --mission s4 --steps 150 --speedup 1

Each row pools ``--flights`` flights against an in-process SITL (the SITL's own world, the
same each time; one warm-up flight first, not counted) and quotes the loop latency
(telemetry receipt → last setpoint sent, per decision, as the report measures it) p50 / p99
over all their decisions. The client is tests/bridge/live_client.py's.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "bridge"))

import numpy as np  # noqa: E402
from live_client import LiveClient  # noqa: E402

from uavbridge.bridge.controller import Flight, FlyOptions  # noqa: E402
from uavbridge.bridge.live import LiveLog, LiveServer  # noqa: E402
from uavbridge.bridge.policy import make_policy  # noqa: E402
from uavbridge.mission import load_mission  # noqa: E402
from uavbridge.sitl.thread import SitlThread  # noqa: E402


def one(mission: str, policy: str, steps: int, speedup: float, client: str | None) -> tuple:
    m = load_mission(mission)
    act, label = make_policy(policy, m)
    server = LiveServer(0) if client else None
    c = None
    if client:
        c = LiveClient(server.port, stall_after=m.uav.count if client == "stalled" else None,
                       timeout=600)
        c.start()
        c.ready.wait(30)
    try:
        with SitlThread(mission=mission, n=m.uav.count, speedup=speedup) as st:
            fl = Flight(m, act, label, FlyOptions(connect=st.connect, max_steps=steps),
                        log=LiveLog(server) if server else None)
            fl.run()
    finally:
        if c is not None:
            c.stop.set()
            c.join(10)
        if server is not None:
            server.close()
    got = 0 if c is None else sum(len(v) for v in c.messages.values())
    return list(fl.latency_ms), got, bool(c and c.stalled.is_set())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mission", default="s4")
    ap.add_argument("--policy", default="s4.pt")
    ap.add_argument("--steps", type=int, default=150)
    ap.add_argument("--speedup", type=float, default=1.0)
    ap.add_argument("--flights", type=int, default=3)
    a = ap.parse_args()
    one(a.mission, a.policy, a.steps, a.speedup, None)  # warm-up: kernels, imports
    print(f"{a.mission} · {a.policy} · {a.steps} decisions at speedup {a.speedup} · load "
          f"average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs")
    print(f"{'client':<20} {'decisions':>9} {'p50 ms':>7} {'p99 ms':>7} {'msgs received':>13}")
    for client in (None, "reading", "stalled"):
        lat, got, stalled = [], 0, True
        for _ in range(a.flights):
            la, g, st = one(a.mission, a.policy, a.steps, a.speedup, client)
            lat += la
            got += g
            stalled &= st
        print(f"{client or 'none (no --live)':<20} {len(lat):>9} {np.percentile(lat, 50):>7.2f} "
              f"{np.percentile(lat, 99):>7.2f} {got:>13}"
              + ("  (stalled all along)" if client == "stalled" and stalled else ""))


if __name__ == "__main__":
    main()
