"""Bridge latency and the largest fleet driven at 10 Hz in real time (issue 6).

Telemetry receipt → setpoint sent, per decision (one batched policy call for the fleet),
with the SITL as a separate process at speedup 1 (10 Hz position telemetry) and the
bridge in this process:

    .venv/bin/python bench/bridge_latency.py --n 9 --seconds 20          # latency, s4 dt
    .venv/bin/python bench/bridge_latency.py --fleet --seconds 15        # fleet table, 10 Hz

Missions (temporary YAML, derived from s4; never shipped): N UAVs in a world scaled so
they fit (side ∝ √N), T = 8 targets (the schema's maximum; ``encircle`` when N = T·k with
k ≤ 16, else ``reach``), 2 random obstacles. ``--fleet`` sets the decision period
``world.dt`` to 0.1 s, so the policy decides at 10 Hz (the default keeps s4's 0.5 s).

A fleet **keeps up** (real time at 10 Hz) when all hold, over the measured window:
  1. ≥ 95 % of decisions on time: taken < one period (100 ms of vehicle time) after
     their due instant;
  2. achieved rate ≥ 95 % of 10 Hz on the wall clock (the SITL's vehicle clock kept
     pace with the wall, and the bridge took a decision per period);
  3. every vehicle gets a setpoint at every decision (none absent / lost);
  4. p99 loop latency (telemetry receipt → last setpoint sent) below the period.
The SITL (N vehicles at 50 Hz physics) runs on the same machine and its CPU time is
printed too: on this 2-core machine, shared with training jobs, the figures are
pessimistic — the load average is printed with each table.
"""

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time

import numpy as np
import yaml

from uavbridge.bridge.controller import Flight, FlyOptions
from uavbridge.bridge.policy import make_policy
from uavbridge.sitl.thread import free_udp_port
from uavbridge.mission import MISSIONS_DIR, parse_mission

FLEET = [9, 32, 64, 100, 128, 192, 253]


def mission_for(n: int, dt: float | None = None) -> str:
    """A temporary mission with ``n`` UAVs derived from s4 (see the module docstring)."""
    d = yaml.safe_load((MISSIONS_DIR / "s4.yaml").read_text())
    s = max(1.0, math.sqrt(n / 16))  # world scale: s4's box holds ≈ 16 UAVs at this spacing
    T = 8 if n >= 8 else n
    k = n // T
    d["name"] = f"bench{n}"
    d["world"]["bounds"] = {"x": [-s, s], "y": [-s, s]}
    if dt is not None:
        d["world"]["dt"] = dt
    d["world"]["max_steps"] = 100_000
    d["uav"]["count"], d["targets"]["count"] = n, T
    d["task"]["uavs_per_target"] = min(k, 16)
    d["task"]["kind"] = "encircle" if n == T * k and k <= 16 else "reach"
    d["uav"]["spawn_separation"] = 0.05
    d["uav"]["spawn"] = {"x": [-0.95 * s, 0.95 * s], "y": [-0.95 * s, -0.55 * s]}
    reg = {"x": [-0.55 * s, 0.55 * s], "y": [0.1 * s, 0.6 * s]}
    d["targets"]["spawn"] = reg
    d["targets"]["motion"]["region"] = reg
    d["obstacles"]["random"]["count"] = 2
    d["obstacles"]["random"]["region"] = {"x": [-0.85 * s, 0.85 * s], "y": [-0.4 * s, -0.05 * s]}
    path = os.path.join(tempfile.mkdtemp(), f"bench{n}.yaml")
    with open(path, "w") as f:
        yaml.safe_dump(d, f)
    parse_mission(open(path).read(), path)
    return path


def _cpu_s(pid: int) -> float:
    try:
        f = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()
        return (int(f[11]) + int(f[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return math.nan


def _pct(a, q):
    return round(float(np.percentile(a, q)), 3) if len(a) else None


def run(n: int, seconds: float, profile: str, dt: float | None = None) -> dict:
    path = mission_for(n, dt)
    m = parse_mission(open(path).read(), path)
    period = m.world.dt
    port = free_udp_port()
    sitl = subprocess.Popen([sys.executable, "-m", "uavbridge.cli", "sitl", "--n", str(n), "--mission", path,
                             "--profile", profile, "--gcs-port", str(port), "--api-port-base", "0",
                             "--port-base", "0", "--tracker-port", "0", "--start", "air", "--quiet"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        act, label = make_policy("apf", m)
        steps = int(seconds / period)
        fl = Flight(m, act, label, FlyOptions(connect=f"udpin:127.0.0.1:{port}", max_steps=steps,
                                              heartbeat_timeout_s=60, end_on_outcome=False))
        lags, walls, present = [], [], []
        orig = fl._log_step

        def log_step(k, t, obs, a, hold, lat, outcome):
            if a is not None:
                lags.append(fl.fleet.clock - t)
                walls.append(time.monotonic())
                present.append(int((fl.view.uav_ok & ~fl.fleet.lost).sum()))
            return orig(k, t, obs, a, hold, lat, outcome)
        fl._log_step = log_step
        cpu0, t0 = (_cpu_s(sitl.pid), time.process_time()), time.monotonic()
        rep = fl.run()
        wall = time.monotonic() - t0
        cpu_sitl, cpu_bridge = _cpu_s(sitl.pid) - cpu0[0], time.process_time() - cpu0[1]
    finally:
        sitl.terminate()
        try:
            sitl.wait(5)
        except subprocess.TimeoutExpired:
            sitl.kill()
    lat = np.array(fl.latency_ms)
    lags = np.array(lags)
    ctl_wall = walls[-1] - walls[0] if len(walls) > 1 else math.nan
    rate = (len(walls) - 1) / ctl_wall if len(walls) > 1 else 0.0
    on_time = float((lags < period).mean()) if len(lags) else 0.0
    all_set = bool(present) and min(present) == n and not rep.get("lost")
    p99 = _pct(lat, 99)
    keeps = (on_time >= 0.95 and rate >= 0.95 / period and all_set
             and p99 is not None and p99 < 1e3 * period and len(walls) >= 0.95 * steps)
    return {"n": n, "period_s": period, "decisions": len(walls), "expected": steps,
            "latency_p50_ms": _pct(lat, 50), "latency_p99_ms": p99,
            "lag_p99_ms": None if not len(lags) else round(1e3 * float(np.percentile(lags, 99)), 1),
            "on_time": round(on_time, 3), "rate_hz": round(rate, 2),
            "min_vehicles_set": min(present) if present else 0, "lost": rep.get("lost"),
            "cpu_bridge_pct": round(100 * cpu_bridge / wall, 0),
            "cpu_sitl_pct": round(100 * cpu_sitl / wall, 0), "keeps_up": bool(keeps)}


def table(rows: list[dict]) -> str:
    out = [f"{'N':>4} {'decisions':>9} {'p50 ms':>7} {'p99 ms':>7} {'lag p99':>8} {'on time':>7} "
           f"{'rate Hz':>7} {'all set':>7} {'bridge%':>7} {'sitl%':>6}  keeps up"]
    for r in rows:
        out.append(f"{r['n']:>4} {r['decisions']:>4}/{r['expected']:<4} {r['latency_p50_ms'] or 0:>7.2f} "
                   f"{r['latency_p99_ms'] or 0:>7.2f} {r['lag_p99_ms'] or 0:>6.0f}ms {r['on_time']:>7.1%} "
                   f"{r['rate_hz']:>7.2f} {'yes' if r['min_vehicles_set'] == r['n'] else 'no':>7} "
                   f"{r['cpu_bridge_pct']:>7.0f} {r['cpu_sitl_pct']:>6.0f}  "
                   f"{'yes' if r['keeps_up'] else 'NO'}")
    ok = [r["n"] for r in rows if r["keeps_up"]]
    out.append(f"largest fleet that keeps up at 10 Hz: {max(ok) if ok else 'none'}"
               f" (of {', '.join(str(r['n']) for r in rows)})")
    return "\n".join(out)


if __name__ == "__main__":
    p = argparse.ArgumentParser()
    p.add_argument("--n", type=int, nargs="+", default=None)
    p.add_argument("--seconds", type=float, default=20.0)
    p.add_argument("--profile", default="ardupilot")
    p.add_argument("--fleet", action="store_true", help=f"10 Hz decisions over N = {FLEET} (or --n)")
    p.add_argument("--json", action="store_true", help="one JSON object per fleet size")
    a = p.parse_args()
    ns = a.n or (FLEET if a.fleet else [9])
    print(f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())} · {os.cpu_count()} cores · "
          f"SITL (separate process, 1×) and bridge share them", flush=True)
    rows = []
    for n in ns:
        r = run(n, a.seconds, a.profile, 0.1 if a.fleet else None)
        rows.append(r)
        print(json.dumps(r) if a.json else f"  N={n}: {json.dumps(r)}", flush=True)
    print(f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())} (after)")
    print(table(rows))
