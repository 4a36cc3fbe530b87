"""The flight report, for people (``format_report``) and machines (the dict, ``--json``)."""

from __future__ import annotations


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
