"""SITL scaling benchmark: the largest N that keeps real time, and the top speedup at N=6.

    .venv/bin/python bench/sitl_scale.py                       # both, 60 s windows (the issue's test)
    .venv/bin/python bench/sitl_scale.py --seconds 10 --ns 100 200 300
    .venv/bin/python bench/sitl_scale.py --only speedup
    .venv/bin/python bench/sitl_scale.py --fidelity env       # the env-step twin
    .venv/bin/python bench/sitl_scale.py --model jsbsim --only realtime --ns 50 64 --seconds 20

Real time: N vehicles airborne (``start="air"``: every one flies its physics each tick),
GLOBAL_POSITION_INT + ATTITUDE at 10 Hz each (plus the default
1–2 Hz streams and the target feed), every vehicle streaming to a GCS port drained by a
separate sink process; pass if sim time / wall time ≥ 0.99 over the window.
Speedup: N=6 asked to run at --max-speedup; the achieved sim/wall ratio is the highest
sustained speedup. CPU % is the SITL process's user+system time over wall time (100 % =
one core); the sink's CPU is reported separately. ``--model jsbsim``: the 6-DOF airframe
(one ``FGFDMExec`` per vehicle at 100 Hz) on its mission variant (``s4_aerosonde``).
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import time

from uavbridge.mission import MISSIONS_DIR
from uavbridge.sitl.options import SitlOptions
from uavbridge.sitl.server import Sitl

_SINK = r"""
import socket, sys, time, resource
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
s.bind(("127.0.0.1", 0)); print(s.getsockname()[1], flush=True)
s.settimeout(0.5); n = 0; t0 = time.monotonic(); last = t0
while True:
    try:
        s.recv(65535); n += 1; last = time.monotonic()
    except socket.timeout:
        if n and time.monotonic() - last > 2: break
r = resource.getrusage(resource.RUSAGE_SELF)
print(n, r.ru_utime + r.ru_stime, flush=True)
"""


# the airframe's 20–30 m/s envelope
MODEL_MISSION = {"jsbsim": {"mission": str(MISSIONS_DIR / "variants" / "s4_aerosonde.yaml")}}


def _cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def run_one(n: int, speedup: float, seconds: float, warm: float = 2.0,
            fidelity: str = "real", model: str = "kinematic") -> dict:
    sink = subprocess.Popen([sys.executable, "-c", _SINK], stdout=subprocess.PIPE, text=True)
    try:
        port = int(sink.stdout.readline())
        sitl = Sitl(SitlOptions(n=n, speedup=speedup, gcs_port=port, api_port_base=0,
                                local_port_base=0, tracker_port=0, quiet=True, start="air",
                                fidelity=fidelity, model=model, **MODEL_MISSION.get(model, {})))
        sitl.open()
        try:
            sitl.run(max_sim_s=warm * speedup)  # compile, settle
            sim0, wall0, cpu0, tx0 = sitl.clock.sim_time, time.monotonic(), _cpu(), sitl.counters["tx_frames"]
            resets0 = sitl.clock.lag_resets
            sitl.run(max_sim_s=sim0 + seconds * speedup)
            wall = time.monotonic() - wall0
            sim = sitl.clock.sim_time - sim0
            out = dict(n=n, speedup_asked=speedup, sim_s=sim, wall_s=wall, rtf=sim / wall,
                       cpu_pct=100 * (_cpu() - cpu0) / wall, tx_per_s=(sitl.counters["tx_frames"] - tx0) / wall,
                       lag_resets=sitl.clock.lag_resets - resets0)
        finally:
            sitl.close()
        got, sink_cpu = sink.communicate(timeout=30)[0].split()
        out["sink_rx"] = int(got)
        out["sink_cpu_s"] = float(sink_cpu)
        return out
    finally:
        if sink.poll() is None:
            sink.kill()
            sink.wait(5)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0, help="measured wall window per run")
    ap.add_argument("--ns", type=int, nargs="+", default=[100, 200, 253])
    ap.add_argument("--max-speedup", type=float, default=400.0)
    ap.add_argument("--only", choices=["realtime", "speedup"])
    ap.add_argument("--fidelity", default="real", choices=["real", "env"])
    ap.add_argument("--model", default="kinematic", choices=["kinematic", "jsbsim"])
    a = ap.parse_args()
    print(f"# {os.cpu_count()} CPUs · load average {os.getloadavg()[0]:.2f} at start · window "
          f"{a.seconds:g} s · fidelity {a.fidelity} · model {a.model}")
    if a.only != "speedup":
        print("# real time, 10 Hz position + attitude per vehicle")
        best = 0
        for n in a.ns:
            r = run_one(n, 1.0, a.seconds, fidelity=a.fidelity, model=a.model)
            ok = r["rtf"] >= 0.99
            best = n if ok else best
            print(f"N={n:4d}  sim/wall={r['rtf']:.3f}  {'PASS' if ok else 'FAIL'}  cpu={r['cpu_pct']:.0f}%"
                  f"  tx={r['tx_per_s']:.0f} msg/s  sink got {r['sink_rx']} (cpu {r['sink_cpu_s']:.1f} s)"
                  f"  lag_resets={r['lag_resets']}", flush=True)
        print(f"largest N in real time: {best}")
    if a.only != "realtime":
        r = run_one(6, a.max_speedup, a.seconds, fidelity=a.fidelity, model=a.model)
        print(f"# N=6 asked {a.max_speedup:g}×: achieved {r['rtf']:.1f}× sim/wall, cpu={r['cpu_pct']:.0f}%,"
              f" tx={r['tx_per_s']:.0f} msg/s")
        r50 = run_one(6, 50.0, min(a.seconds, 20.0), fidelity=a.fidelity, model=a.model)
        print(f"# N=6 at 50×: sim/wall={r50['rtf'] / 50:.3f} of asked, cpu={r50['cpu_pct']:.0f}%")


if __name__ == "__main__":
    main()
