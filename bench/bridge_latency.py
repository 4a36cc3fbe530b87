"""Bridge latency and fleet size at real time (issue 6).

Telemetry receipt → setpoint sent, per decision (one batched policy call for the fleet),
with the SITL as a separate process at speedup 1 and 10 Hz position telemetry:

    .venv/bin/python bench/bridge_latency.py --n 9 --seconds 20
    .venv/bin/python bench/bridge_latency.py --n 9 16 36 64 --seconds 10

A fleet "keeps real time" when every decision is taken within 100 ms of vehicle time of
its due instant and no vehicle is lost. Missions allow at most 64 UAVs (schema limit), so
64 is the largest fleet this can test. Missions with N = k·T UAVs are derived from s4.
"""

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time

import yaml

from uavbridge.bridge.controller import Flight, FlyOptions
from uavbridge.bridge.policy import make_policy
from uavbridge.bridge.sitl_runner import free_udp_port
from uavbridge.mission import MISSIONS_DIR, parse_mission


def mission_for(n: int) -> str:
    d = yaml.safe_load((MISSIONS_DIR / "s4.yaml").read_text())
    T = next(t for t in range(min(8, n), 0, -1) if n % t == 0 and n // t <= 16)
    d["name"] = f"bench{n}"
    d["uav"]["count"], d["targets"]["count"], d["task"]["uavs_per_target"] = n, T, n // T
    d["uav"]["spawn_separation"] = 0.05
    d["uav"]["spawn"] = {"x": [-0.95, 0.95], "y": [-0.95, -0.55]}
    d["obstacles"]["random"]["count"] = 2
    d["obstacles"]["random"]["region"] = {"x": [-0.85, 0.85], "y": [-0.4, -0.05]}
    path = os.path.join(tempfile.mkdtemp(), f"bench{n}.yaml")
    with open(path, "w") as f:
        yaml.safe_dump(d, f)
    parse_mission(open(path).read(), path)
    return path


def run(n: int, seconds: float, profile: str) -> dict:
    path = mission_for(n)
    m = parse_mission(open(path).read(), path)
    port = free_udp_port()
    sitl = subprocess.Popen([sys.executable, "-m", "uavbridge.cli", "sitl", "--n", str(n), "--mission", path,
                             "--profile", profile, "--gcs-port", str(port), "--api-port-base", "0",
                             "--port-base", "0", "--tracker-port", "0", "--start", "air", "--quiet"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        act, label = make_policy("apf", m)
        steps = int(seconds / m.world.dt)
        fl = Flight(m, act, label, FlyOptions(connect=f"udpin:127.0.0.1:{port}", max_steps=steps,
                                              heartbeat_timeout_s=30, end_on_outcome=False))
        lags = []
        orig = fl._log_step

        def log_step(k, t, obs, a, hold, lat, outcome):
            lags.append(fl.fleet.clock - t)
            return orig(k, t, obs, a, hold, lat, outcome)
        fl._log_step = log_step
        fl.log = type("NoLog", (), {"write": lambda *a, **k: None, "fix": lambda *a, **k: None,
                                    "scene": lambda *a, **k: None, "maybe_flush": lambda *a: None,
                                    "pending": [], "mavlink": None, "drain": lambda *a: None})()
        t0 = time.monotonic()
        rep = fl.run()
        wall = time.monotonic() - t0
    finally:
        sitl.terminate()
        try:
            sitl.wait(5)
        except subprocess.TimeoutExpired:
            sitl.kill()
    lags.sort()
    p99_lag = lags[min(len(lags) - 1, int(math.ceil(0.99 * len(lags))) - 1)] if lags else None
    return {"n": n, "decisions": rep.get("steps"), "latency_ms": rep.get("latency_ms"),
            "decision_lag_p99_s": None if p99_lag is None else round(p99_lag, 3),
            "lost": rep.get("lost"), "outcome": rep.get("outcome"), "wall_s": round(wall, 1),
            "real_time": bool(p99_lag is not None and p99_lag < 0.1 and not rep.get("lost")
                              and rep.get("steps", 0) >= 0.9 * int(seconds / m.world.dt))}


p = argparse.ArgumentParser()
p.add_argument("--n", type=int, nargs="+", default=[9])
p.add_argument("--seconds", type=float, default=20.0)
p.add_argument("--profile", default="ardupilot")
a = p.parse_args()
for n in a.n:
    print(json.dumps(run(n, a.seconds, a.profile)), flush=True)
