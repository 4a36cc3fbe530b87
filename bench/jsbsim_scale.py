"""JSBSim scaling benchmark: the largest N of 6-DOF vehicles that keeps real time.

    .venv/bin/python bench/jsbsim_scale.py                  # bisect N, 10 s sim windows
    .venv/bin/python bench/jsbsim_scale.py --ns 25 50 100   # just these N
    .venv/bin/python bench/jsbsim_scale.py --profile 50     # cProfile one window at N=50

Each vehicle (``sim/jsbsim_airframe.py``, one ``FGFDMExec`` each) is stepped at the
physics rate (``--dt``, 1/120 s) with guidance and the inner loops in the loop on every
step: a course setpoint per vehicle, changed every ``--turn-every`` s, goes through a
course-error → bank law (the shape of L1 guidance) to the bank / airspeed / altitude
demands the fleet flies. The fleet runs free (no pacing); real time holds if
sim time / wall time ≥ 1 over the window. CPU is ``time.process_time`` over wall time
(100 % = one core; the fleet is single-threaded), with the machine's core count and load.
"""

from __future__ import annotations

import argparse
import cProfile
import math
import os
import pstats
import time

import numpy as np

from uavbridge.mavlink.geo import Geo
from uavbridge.mission import load_mission
from uavbridge.sim.jsbsim_airframe import DEFAULT_DT, JsbsimFleet, Pose

V = 20.0
BANK_MAX = math.radians(45.0)
NAV_K = 2.0 * math.pi / 20.0  # NAVL1_PERIOD 20 s, damping 1: a = K·V·sin(η)


def _bank_demand(course_cmd: np.ndarray, s: dict) -> np.ndarray:
    gs = np.maximum(s["gs"], 1.0)
    eta = np.clip((course_cmd - s["course"] + np.pi) % (2 * np.pi) - np.pi, -np.pi / 2,
                  np.pi / 2)
    return np.clip(-np.arctan(NAV_K * gs * np.sin(eta) / 9.80665), -BANK_MAX, BANK_MAX)


def run_one(n: int, seconds: float, dt: float, turn_every: float, seed: int = 0) -> dict:
    rng = np.random.default_rng(seed)
    fleet = JsbsimFleet(n, dt=dt, geo=Geo.of(load_mission("s4")))
    for i in range(n):
        fleet.reset(i, Pose(x=60.0 * (i % 20), y=60.0 * (i // 20), alt=60.0 + i % 5,
                            psi=0.5 * math.pi, airspeed=V))
    dem = np.tile([0.0, V, 60.0], (n, 1))
    course_cmd = np.full(n, 0.5 * math.pi)
    steps = round(seconds / dt)
    every = max(1, round(turn_every / dt))
    s = fleet.state()
    wall0, cpu0 = time.perf_counter(), time.process_time()
    for k in range(steps):
        if k % every == 0:
            course_cmd = rng.uniform(-math.pi, math.pi, n)
        dem[:, 0] = _bank_demand(course_cmd, s)
        s = fleet.step(dem)
    wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    return {"n": n, "sim_s": steps * dt, "wall_s": wall, "cpu_s": cpu,
            "rt": steps * dt / wall, "cpu_pct": 100.0 * cpu / wall,
            "us_per_vehicle_step": 1e6 * cpu / (steps * n), "crashed": int(s["crashed"].sum())}


def _print(r: dict) -> None:
    ok = "real time" if r["rt"] >= 1.0 else "behind"
    print(f"N={r['n']:4d}  sim/wall {r['rt']:6.2f} ({ok})  CPU {r['cpu_pct']:5.1f} %  "
          f"{r['us_per_vehicle_step']:6.1f} µs CPU per vehicle-step  crashed {r['crashed']}",
          flush=True)


def bisect(seconds: float, dt: float, turn_every: float, lo: int = 1, hi: int = 512) -> int:
    """The largest N in [lo, hi] with sim/wall ≥ 1 (doubling up, then halving the gap)."""
    best, n = 0, max(lo, 16)
    while n <= hi:
        r = run_one(n, seconds, dt, turn_every)
        _print(r)
        if r["rt"] < 1.0:
            break
        best, n = n, n * 2
    top = min(n, hi + 1)
    while top - best > max(2, best // 16):
        mid = (best + top) // 2
        r = run_one(mid, seconds, dt, turn_every)
        _print(r)
        best, top = (mid, top) if r["rt"] >= 1.0 else (best, mid)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float, default=10.0, help="sim seconds per window")
    ap.add_argument("--dt", type=float, default=DEFAULT_DT, help="physics step, s")
    ap.add_argument("--turn-every", type=float, default=10.0, help="new course setpoints, s")
    ap.add_argument("--ns", type=int, nargs="*", help="measure these N instead of bisecting")
    ap.add_argument("--profile", type=int, metavar="N", help="cProfile one window at N")
    a = ap.parse_args()
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    print(f"{cores} cores, load average {os.getloadavg()[0]:.2f}; physics {1 / a.dt:.0f} Hz; "
          f"{a.seconds:g} s sim windows", flush=True)
    if a.profile:
        prof = cProfile.Profile()
        prof.enable()
        _print(run_one(a.profile, a.seconds, a.dt, a.turn_every))
        prof.disable()
        pstats.Stats(prof).sort_stats("tottime").print_stats(15)
    elif a.ns:
        for n in a.ns:
            _print(run_one(n, a.seconds, a.dt, a.turn_every))
    else:
        best = bisect(a.seconds, a.dt, a.turn_every)
        print(f"largest N in real time: {best} (single process, one core)")


if __name__ == "__main__":
    main()
