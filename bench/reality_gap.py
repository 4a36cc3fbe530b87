"""Reality gap: the shipped policies flown over MAVLink, free-running, against the SITL's
fidelities and weathers, next to ``eval`` of the same episodes in the env.

    .venv/bin/python bench/reality_gap.py --missions s4 --episodes 50 --speedup 10 --json gap.json
    .venv/bin/python bench/reality_gap.py --missions s4 --speedup 1 --episodes 3 \\
        --conditions env-twin,real-calm --json gap.json --md gap.md

Each condition is ``fly --episodes N --seed S --no-lockstep`` (one in-process SITL, its
scenario reset per episode, so episode i is eval's episode i of seed S) vs ``eval
--episodes N --seed S``. Wind rows give the mean speed and the Dryden gust intensity; the
wind direction is drawn per episode from the seed (the mission's default range 0–360°).
The decision latency is the bridge's own (telemetry in → setpoints out) in sim time, wall ×
speedup: free-running, a setpoint acts that much later than the link's delay alone, so a
fast speedup flies a longer delay than ``eval`` draws. A flight's steps are judged as
``eval`` judges them, on the true states (the in-process SITL's, ``uavbridge/sitl/truth.py``);
``--judge telemetry`` judges them on what a ground station sees instead (positions a GPS
latency old, with the fix's noise).
The JSBSim rows fly ``missions/variants/sN_aerosonde.yaml`` (the airframe's speed range)
on both sides, the checkpoint flown there as ``--any-mission`` does. ``--json`` keeps the
rows of earlier runs (a row is replaced by a run of the same mission, condition and
speedup) and is rewritten after every row, so a long run can be read as it goes.
``--gust-paths K`` also evaluates the gusty rows' episodes on K gust paths (path 0 is
``eval``'s; ``uavbridge/harness/gust_paths.py``): the SITL meets another realization of the
same gusts, so the flight's gap reads against that spread (mean and range in the table).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import time
from datetime import datetime, timezone
from pathlib import Path

from uavbridge.harness.gust_paths import SALTS, path_spread
from uavbridge.harness.parity import env_policy, run_parity_set
from uavbridge.mission import MISSIONS_DIR, load_mission
from uavbridge.seeds import HELD_OUT_SEED

GUSTS = 1.5  # m/s, Dryden σ_u = σ_v: between MIL-F-8785C's light (1.2) and moderate (2.4) at 60 m

CONDITIONS: dict[str, tuple[str, dict]] = {
    "env-twin": ("env-step twin (`--fidelity env`)", {"fidelity": "env"}),
    "real-calm": ("realistic kinematic, calm", {"fidelity": "real", "wind": 0.0, "gusts": 0.0}),
    "real-wind3": (f"realistic kinematic, 3 m/s + {GUSTS:g} m/s gusts",
                   {"fidelity": "real", "wind": 3.0, "gusts": GUSTS}),
    "real-wind5": (f"realistic kinematic, 5 m/s + {GUSTS:g} m/s gusts",
                   {"fidelity": "real", "wind": 5.0, "gusts": GUSTS}),
    "real-wind6": (f"realistic kinematic, 6 m/s + {GUSTS:g} m/s gusts",
                   {"fidelity": "real", "wind": 6.0, "gusts": GUSTS}),
    "jsbsim-calm": ("JSBSim Aerosonde, calm", {"fidelity": "real", "model": "jsbsim",
                                               "wind": 0.0, "gusts": 0.0}),
    "jsbsim-wind5": ("JSBSim Aerosonde, steady 5 m/s", {"fidelity": "real", "model": "jsbsim",
                                                       "wind": 5.0, "gusts": 0.0}),
}


def mission_of(mission: str, condition: str) -> tuple[str, bool]:
    """→ (the mission to fly, whether the checkpoint flies a mission not its own)."""
    if CONDITIONS[condition][1].get("model") == "jsbsim":
        return str(MISSIONS_DIR / "variants" / f"{mission}_aerosonde.yaml"), True
    return mission, False


def _cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def gust_spread(name: str, condition: str, pol: str, episodes: int, seed: int,
                paths: int, any_mission: bool) -> dict | None:
    """``eval`` of the episodes on ``paths`` gust paths (None: no paths asked, or no gusts)."""
    from uavbridge.sitl.physics import with_wind
    c = CONDITIONS[condition][1]
    if paths < 2 or not c.get("gusts"):
        return None
    m = load_mission(name)
    em = with_wind(m, c.get("wind"), c.get("wind_dir"), c["gusts"])
    return path_spread(em, env_policy(m, pol, not any_mission), episodes, seed, paths)


def measure(mission: str, condition: str, episodes: int, seed: int, speedup: float,
            policy: str | None, judge: str = "truth", gust_paths: int = 0) -> dict:
    name, any_mission = mission_of(mission, condition)
    pol = policy or f"{mission}.pt"
    load0, cpu0 = os.getloadavg()[0], _cpu()
    r = run_parity_set(name, pol, episodes, seed, speedup, lockstep=False,
                       sitl=CONDITIONS[condition][1], any_mission=any_mission, judge=judge)
    ev, fl = r["eval"], r["fly"]
    # after the flight: the bench's CPU and load figures are the flight's alone
    cpu_pct, load1 = round(100 * (_cpu() - cpu0) / r["wall_s"]), os.getloadavg()[0]
    spread = gust_spread(name, condition, pol, episodes, seed, gust_paths, any_mission)
    return {"mission": mission, "flown": Path(name).stem, "condition": condition,
            "label": CONDITIONS[condition][0], "policy": pol, "episodes": episodes, "seed": seed,
            "speedup": speedup, "any_mission": any_mission, "judge": judge,
            "truth_missed": r["truth_missed"],
            "eval": {k: ev[k] for k in ("success_rate", "collision_rate", "avg_step_cost", "mean_steps")},
            "fly": {k: fl[k] for k in ("success_rate", "collision_rate", "avg_step_cost", "mean_steps")},
            "gap_points": r["gap_points"], "outcome_agreement": r["outcome_agreement"],
            "fly_outcomes": r["fly_outcomes"], "eval_outcomes": r["eval_outcomes"],
            "latency_ms": r["fly_latency_ms"], "wall_s": round(r["wall_s"], 1),
            "sim_per_wall": round(r["sitl_sim_s"] / r["wall_s"], 2),
            "cpu_pct": cpu_pct, "load_avg": [round(load0, 2), round(load1, 2)],
            "eval_gust_paths": spread,
            "date": datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")}


def _f(x, fmt: str = ".2f") -> str:
    return "–" if x is None else format(x, fmt)


def _latency(r: dict) -> str:
    """The bridge's latency in sim time (wall × speedup): what free-running adds to the link."""
    lat = r.get("latency_ms")
    if not lat:
        return "–"
    return f"{lat['p50'] * r['speedup']:.0f} / {lat['p99'] * r['speedup']:.0f}"


def _paths(r: dict) -> str:
    g = r.get("eval_gust_paths")
    return "–" if not g else f"{g['mean']:.3f} ({g['min']:.3f}–{g['max']:.3f}, {g['paths']})"


def table(rows: list[dict]) -> str:
    """The markdown table of ``rows``: fly / eval per figure, and the success gap."""
    out = ["| mission | condition | speedup | judged on | N | success fly / eval (gap, points) | "
           "eval over gust paths: mean (range, paths) | collisions "
           "fly / eval | step cost fly / eval | same outcome | decision latency p50 / p99, sim ms "
           "| sim/wall | bench CPU | load avg |",
           "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        fl, ev = r["fly"], r["eval"]
        out.append(
            f"| {r['flown']} | {r['label']} | {r['speedup']:g}× | {r.get('judge', 'telemetry')} | "
            f"{r['episodes']} | "
            f"{_f(fl['success_rate'])} / {_f(ev['success_rate'])} ({r['gap_points']:+.1f}) | "
            f"{_paths(r)} | "
            f"{_f(fl['collision_rate'])} / {_f(ev['collision_rate'])} | "
            f"{_f(fl['avg_step_cost'], '.1f')} / {_f(ev['avg_step_cost'], '.1f')} | "
            f"{_f(r['outcome_agreement'], '.0%')} | {_latency(r)} | {r['sim_per_wall']:g} | "
            f"{r['cpu_pct']} % | "
            f"{r['load_avg'][0]:g}–{r['load_avg'][1]:g} |")
    return "\n".join(out) + "\n"


def _load(path: str | None) -> list[dict]:
    if path and Path(path).exists():
        return json.loads(Path(path).read_text())
    return []


def _store(rows: list[dict], row: dict) -> None:
    def key(r: dict) -> tuple:
        return r["mission"], r["condition"], r["speedup"], r.get("judge", "telemetry")
    rows[:] = [r for r in rows if key(r) != key(row)] + [row]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--missions", default="s3,s4,s5", help="comma-separated, e.g. s4 or s3,s4,s5")
    ap.add_argument("--conditions", default=",".join(CONDITIONS),
                    help=f"comma-separated, of: {', '.join(CONDITIONS)}")
    ap.add_argument("--episodes", type=int, default=50)
    ap.add_argument("--seed", type=int, default=HELD_OUT_SEED)
    ap.add_argument("--speedup", type=float, default=10.0)
    ap.add_argument("--policy", help="a checkpoint for every mission (default: the shipped sN.pt)")
    ap.add_argument("--judge", choices=("truth", "telemetry"), default="truth",
                    help="the flight's steps judged on the SITL's true states, as eval judges "
                         "(default), or on the telemetry a ground station sees")
    ap.add_argument("--gust-paths", type=int, default=0, metavar=f"0|2..{len(SALTS)}",
                    help="also eval the gusty rows' episodes on this many gust paths")
    ap.add_argument("--json", help="rows, kept across runs and rewritten after each row")
    ap.add_argument("--md", help="write the markdown table of all rows in --json (or of this run) here")
    a = ap.parse_args()
    conds = [c for c in a.conditions.split(",") if c]
    bad = [c for c in conds if c not in CONDITIONS]
    if bad:
        ap.error(f"--conditions: unknown {', '.join(bad)} (known: {', '.join(CONDITIONS)})")
    if a.episodes < 1 or a.speedup <= 0:
        ap.error("--episodes must be ≥ 1 and --speedup > 0")
    if a.gust_paths and not 2 <= a.gust_paths <= len(SALTS):
        ap.error(f"--gust-paths must be 0 or in 2..{len(SALTS)}")
    rows = _load(a.json)
    print(f"# {os.cpu_count()} CPUs · load average {os.getloadavg()[0]:.2f} at start · "
          f"{a.episodes} episodes, seed {a.seed}, {a.speedup:g}×, free-running", flush=True)
    for m in [m for m in a.missions.split(",") if m]:
        for c in conds:
            t = time.monotonic()
            try:
                row = measure(m, c, a.episodes, a.seed, a.speedup, a.policy, a.judge,
                              a.gust_paths)
            except Exception as e:  # one failed condition must not lose the others' rows
                print(f"{m} {c}: FAILED {type(e).__name__}: {e}", flush=True)
                continue
            _store(rows, row)
            if a.json:
                Path(a.json).write_text(json.dumps(rows, indent=1))
            print(table([row]).splitlines()[-1] + f"  ({time.monotonic() - t:.0f} s)", flush=True)
    if a.md:
        Path(a.md).write_text(table(rows))
    print(table(rows))


if __name__ == "__main__":
    main()
