"""Which realistic effect costs a policy its success: the mission in calm air with one
sensor or link effect at a time, next to ``--nominal`` and to all of them together.

    .venv/bin/python tools/effect_trace.py --mission s4 --policy s4_real.pt --episodes 200

Rows (each in calm air; the roll time constant drawn from its range except in the first):
nominal; no sensor or link effect (GPS at 50 Hz); GPS at the mission's rate; that plus GPS
noise; plus GPS latency; plus setpoint delay and jitter; all of them (what ``sitl --wind 0
--gusts 0`` flies). Ranges are the mission's ``sensors:`` block (or its defaults). Each row's
observation is led over that row's expected delays (``--lead auto``; ``off``: not led).
"""

from __future__ import annotations

from _policy import parse

from uavbridge.mission_realism import Sensors, Wind
from uavbridge.sim.rollout import evaluate


def main() -> None:
    a, m, fly = parse(__doc__, policy="apf", episodes=200)
    m = m.model_copy(update={"world": m.world.model_copy(
        update={"wind": Wind(speed=0.0, gusts=0.0)})})
    s = m.sensors or Sensors()
    d = s.model_dump()
    quiet = dict(gps_lag_ms=0.0, gps_noise_m=0.0, gps_vel_noise=0.0, alt_noise_m=0.0,
                 heading_noise_deg=0.0, attitude_noise_deg=0.0, setpoint_delay_ms=0.0,
                 decision_jitter_ms=0.0)
    rows = [
        ("no sensor or link effect, GPS at 50 Hz", dict(quiet, gps_rate_hz=50.0)),
        (f"GPS at {s.gps_rate_hz:g} Hz", quiet),
        ("+ GPS noise", dict(quiet, gps_noise_m=d["gps_noise_m"], gps_vel_noise=d["gps_vel_noise"])),
        ("+ GPS latency", dict(quiet, gps_lag_ms=d["gps_lag_ms"])),
        ("+ setpoint delay and jitter", dict(quiet, setpoint_delay_ms=d["setpoint_delay_ms"],
                                            decision_jitter_ms=d["decision_jitter_ms"])),
        ("all of them", {}),
    ]
    print(f"# {m.name} · {a.policy} · {a.episodes} episodes, seed {a.seed}, calm air, shield on")
    print("| world | success | collisions | timeouts | step cost |\n| --- | --- | --- | --- | --- |")

    def row(label: str, r: dict) -> None:
        cost = "–" if r["avg_step_cost"] is None else f"{r['avg_step_cost']:.1f}"
        print(f"| {label} | {r['success_rate']:.3f} | {r['collision_rate']:.3f} | "
              f"{r['timeout_rate']:.3f} | {cost} |", flush=True)

    row("nominal (`--nominal`)", evaluate(m, fly, a.episodes, a.seed, nominal=True,
                                          lead=a.lead, speed=a.speed).summary())
    for label, fields in rows:
        mv = m.model_copy(update={"sensors": Sensors(**{**d, **fields})})
        row(label, evaluate(mv, fly, a.episodes, a.seed, lead=a.lead, speed=a.speed).summary())


if __name__ == "__main__":
    main()
