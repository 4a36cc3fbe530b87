"""The flight report, for people (``format_report``) and machines (the dict, ``--json``)."""

from __future__ import annotations

import time

import numpy as np

from uavbridge.sim.rollout import shield_line


def format_report(r: dict) -> str:
    def f(x, nd=1, unit=""):
        return "n/a" if x is None else f"{x:.{nd}f}{unit}"
    lines = [f"{r['mission']} · {r['policy']} · {r.get('profile')} · {r['vehicles']} vehicles",
             f"  outcome        {r.get('outcome')}  (success: {'yes' if r.get('success') else 'no'})",
             f"  step cost      {r.get('step_cost') if r.get('step_cost') is not None else 'n/a'}"
             f"  (steps flown {r.get('steps', 0)})",
             f"  collisions     {r.get('collisions', 0)}",
             f"  min separation {f(r.get('min_separation_m'), 1, ' m')} UAV–UAV, "
             f"{f(r.get('min_obstacle_gap_m'), 1, ' m')} to obstacles"]
    if "shield" in r:
        line = shield_line(r["shield"], r.get("shield_rate", 0.0), r.get("shield_dpsi_deg"),
                           r.get("shield_dv_mps"))
        lines.append(f"  shield         {line}")
    lat = r.get("latency_ms")
    if lat:
        lines.append(f"  latency        p50 {lat['p50']:.2f} ms · p99 {lat['p99']:.2f} ms "
                     f"(telemetry receipt → setpoint sent, {lat['n']} decisions)")
    if r.get("lost"):
        lines.append(f"  lost vehicles  {', '.join(map(str, r['lost']))} (masked in the others' observations)")
    lines.append("  links          sysid  rx msgs  tx msgs  max gap s  lost")
    for s in r.get("links", []):
        lines.append(f"                 {s['sysid']:>5}  {s['rx_msgs']:>7}  {s['tx_msgs']:>7}  "
                     f"{s['max_gap_s']:>9.3f}  {'yes' if s['lost'] else 'no'}")
    for n in r.get("notes", []):
        lines.append(f"  note: {n}")
    lines.append(f"  vehicles left in {r.get('end_mode', 'loiter').upper()}")
    return "\n".join(lines)


def link_stats(link, lost) -> list[dict]:
    """Per-vehicle link counters for the report; ``lost``: the fleet's lost flags now."""
    out = []
    now = time.monotonic()
    for i, s in enumerate(link.stats):
        out.append({"sysid": i + 1, "rx_msgs": s.rx_msgs, "tx_msgs": s.tx_msgs,
                    "rx_bytes": s.rx_bytes, "tx_bytes": s.tx_bytes,
                    "max_gap_s": round(s.max_gap_s, 3),
                    "silent_s": None if s.last_wall is None else round(now - s.last_wall, 3),
                    "lost": bool(lost[i]) or s.lost_events > 0})
    return out


def latency_summary(latency_ms: list[float]) -> dict | None:
    if not latency_ms:
        return None
    lat = np.array(latency_ms)
    return {"p50": round(float(np.percentile(lat, 50)), 3),
            "p99": round(float(np.percentile(lat, 99)), 3),
            "max": round(float(lat.max()), 3), "n": int(len(lat))}


def flight_meta(m, targets: int, profile, label: str, obstacles, scenario) -> dict:
    """The log's ``/bridge/meta`` record: the mission's world as flown."""
    b = m.world.bounds
    return {"mission": m.name, "mission_hash": m.content_hash, "vehicles": m.uav.count,
            "targets": targets, "profile": profile, "policy": label,
            "bounds": [b.x.min, b.x.max, b.y.min, b.y.max], "dt": m.world.dt,
            "ring": [m.task.ring.inner, m.task.ring.outer], "uav_radius": m.uav.radius,
            "metres_per_unit": m.world.metres_per_unit,
            "origin": [m.world.origin.lat, m.world.origin.lon, m.world.origin.alt],
            "obstacles": [list(c) for c in obstacles],
            "episode": None if scenario is None else dict(zip(("index", "of", "seed"), scenario)),
            "mission_json": m.model_dump(mode="json")}
