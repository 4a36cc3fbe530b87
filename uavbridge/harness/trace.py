"""Env vs wire, step by step: the same episode in the env and flown over MAVLink.

:func:`env_trace` rolls the episode out in the env (``evaluate``'s episode ``i`` of the set
``(episodes, seed)``); :func:`wire_trace` flies it with the bridge against an in-process
SITL (its scenario reset starts the env's initial state) and records both sides of the
wire: what the bridge saw and did at each decision (world, observation, action,
setpoint, wall time) and what the SITL's physics did at every 50 Hz tick (vehicle and
target states, the setpoint guidance applied). :func:`compare` lines them up per step:

* ``div_m`` / ``div_deg``: SITL truth at decision time ``t_k`` vs the env's state at step
  ``k`` (the trajectories' divergence, max over vehicles);
* ``obs_m`` / ``obs_deg`` / ``obs_tgt_m``: the world the bridge built for ``t_k`` vs the
  SITL's truth at ``t_k`` (telemetry staleness, extrapolation, quantization);
* ``apply_ms``: sim time from ``t_k`` until the SITL's guidance flew decision ``k``'s
  setpoint (per vehicle, max; the env applies it at ``t_k``);
* ``model_m`` / ``model_deg``: SITL truth at ``t_{k+1}`` vs one env step (``step_one``,
  ``dt``) from the SITL truth at ``t_k`` with the setpoint the bridge sent — the wire's
  transition error for the same state and action (timing + dynamics);
* ``act_diff``: the bridge's action vs the env's at the same step;
* ``gap_env_m`` / ``gap_wire_m``: smallest UAV–obstacle surface gap.

``tools/trace_diff.py`` is the command line.
"""

from __future__ import annotations

import argparse
import math
import sys
import time

import numpy as np

from uavbridge.mission import Mission, load_mission
from uavbridge.sim.vehicle import (
    S_PSI, S_V, S_X, S_Y, pack_limits, step_one, wrap_angle,
)


def env_trace(mission: Mission, policy: str, episode: int = 0, episodes: int = 1,
              seed: int | None = None) -> dict:
    """Episode ``episode`` of ``eval --episodes episodes --seed seed`` in the env: per step
    the UAV and target states (before the action), the observation and the action."""
    from uavbridge.harness.parity import env_policy
    from uavbridge.sim.env import UavEnv
    from uavbridge.sim.rollout import episode_slot
    seed = mission.seed if seed is None else seed
    e, r = episode_slot(episode, episodes)
    E = min(episodes, 1024)
    env = UavEnv(mission, num_envs=E, seed=seed, with_force=policy == "apf",
                 fidelity="env")  # the env twin's world
    act = env_policy(mission, policy)
    rounds = 0
    rec: dict = {"uav": [], "tgt": [], "obs": [], "act": [], "obst": None}
    while True:
        if rounds == r:
            if rec["obst"] is None:
                rec["obst"] = env.obst[e][env.obst_ok[e]].copy()
            rec["uav"].append(env.uav[e].copy())
            rec["tgt"].append(env.tgt[e].copy())
            rec["obs"].append(env.obs[e].copy())
        a = act(env.obs, env)
        if rounds == r:
            rec["act"].append(np.asarray(a[e], np.float64).copy())
        _, _, done, info = env.step(a)
        if done[e]:
            if rounds == r:
                rec["outcome"] = ("success" if info["success"][e] else "collision" if info["collision"][e]
                                  else "out_of_bounds" if info["out_of_bounds"][e] else "timeout")
                rec["steps"] = int(info["steps"][e])
                return rec
            rounds += 1
            rec = {"uav": [], "tgt": [], "obs": [], "act": [], "obst": None}


class _Probe:
    """Records the SITL's physics per tick (wraps ``Sitl.step`` of one instance)."""

    def __init__(self, sitl) -> None:
        self.sitl = sitl
        self.t: list[float] = []
        self.uav: list[np.ndarray] = []
        self.tgt: list[np.ndarray] = []
        self.sp: list[np.ndarray] = []
        self.frozen: list[bool] = []
        inner = sitl.step

        def step() -> None:
            inner()
            s = self.sitl
            self.t.append(s.clock.sim_time)
            self.uav.append(s.states.copy())
            self.tgt.append(s.world.tgt.copy())
            sp = s.setpoints.copy()  # the guidance command each vehicle flew this tick
            rs = getattr(s, "response", None)
            if rs is not None:  # shaped: the command, not this tick's point of its period
                sp[rs.mask] = rs.cmd[rs.mask]
            self.sp.append(sp)
            self.frozen.append(s.frozen_until is not None)
        sitl.step = step

    def arrays(self) -> dict:
        return {"t": np.array(self.t), "uav": np.array(self.uav), "tgt": np.array(self.tgt),
                "sp": np.array(self.sp), "frozen": np.array(self.frozen)}


def wire_trace(mission_name: str, policy: str, episode: int = 0, episodes: int = 1,
               seed: int | None = None, speedup: float = 10.0, profile: str = "ardupilot",
               rate_hz: float = 10.0, guided_response: str = "env", **fly_options) -> dict:
    """Fly the episode over MAVLink against an in-process SITL; → the bridge's per-decision
    record, the SITL's per-tick record and the report."""
    from uavbridge.bridge.controller import Flight, FlyOptions
    from uavbridge.bridge.policy import make_policy
    from uavbridge.sitl.thread import SitlThread
    m = load_mission(mission_name)
    seed = m.seed if seed is None else seed
    act, label = make_policy(policy, m)
    steps: list[dict] = []

    class Traced(Flight):
        def _log_step(self, k, t, obs, a, hold, lat, outcome) -> None:
            v = self.view
            steps.append({"k": k, "t": t, "wall": time.monotonic(), "uav": v.uav.copy(),
                          "uav_ok": v.uav_ok.copy(), "tgt": v.tgt.copy(), "obs": obs.copy(),
                          "act": None if a is None else np.asarray(a, np.float64).copy(),
                          "sp": self.stream.sp.copy(), "outcome": outcome})

    old = sys.getswitchinterval()
    sys.setswitchinterval(0.0005)
    try:
        opt = FlyOptions(profile=profile, rate_hz=rate_hz, scenario=(episode, episodes, seed),
                         **fly_options)
        fl = Traced(m, act, label, opt)
        st = SitlThread(n=m.uav.count, mission=mission_name, profile=profile, speedup=speedup,
                        seed=seed, start="air", handshake_speedup=1.0, guided_response=guided_response,
                        fidelity="env")
        probe = _Probe(st.sitl)
        with st:
            fl.opt.connect = st.connect
            fl.on_handover = st.on_handover
            report = fl.run()
    finally:
        sys.setswitchinterval(old)
    crit = [f"vehicle {i + 1}: {t}" for i, sev, t in fl.fleet.texts if sev <= 2]  # ≤ CRITICAL
    return {"steps": steps, "ticks": probe.arrays(), "report": report, "t0": fl.t0,
            "failsafes": crit,
            "mpu": m.world.metres_per_unit,
            "obstacles": np.array(fl.obstacles)}


def _pos_err_m(a: np.ndarray, b: np.ndarray, mpu: float) -> float:
    return float(np.hypot(a[:, S_X] - b[:, S_X], a[:, S_Y] - b[:, S_Y]).max() * mpu)


def _psi_err_deg(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.degrees(np.abs([wrap_angle(x - y) for x, y in zip(a[:, S_PSI], b[:, S_PSI])])).max())


def _min_gap(uav: np.ndarray, obst: np.ndarray, r_uav: float) -> float:
    if len(obst) == 0:
        return math.inf
    d = np.hypot(uav[:, None, S_X] - obst[None, :, 0], uav[:, None, S_Y] - obst[None, :, 1])
    return float((d - obst[None, :, 2] - r_uav).min())


def compare(mission: Mission, env: dict, wire: dict) -> list[dict]:
    """Per decision step: the figures of the module docstring."""
    mpu, dt = mission.world.metres_per_unit, mission.world.dt
    lim = pack_limits(mission.uav, mpu)
    tk = wire["ticks"]
    tick_t = tk["t"]

    def at(t: float) -> int | None:
        j = int(np.searchsorted(tick_t, t - 1e-6))
        return j if j < len(tick_t) and abs(tick_t[j] - t) < 1e-6 else None

    rows = []
    ws = wire["steps"]
    for s in ws:
        k, t = s["k"], s["t"]
        j = at(t)
        row: dict = {"k": k, "t": round(t - wire["t0"], 3)}
        if j is None:
            rows.append(row)
            continue
        truth, ttruth = tk["uav"][j], tk["tgt"][j]
        ok = s["uav_ok"]
        row["obs_m"] = _pos_err_m(s["uav"][ok], truth[ok], mpu) if ok.any() else None
        row["obs_deg"] = _psi_err_deg(s["uav"][ok], truth[ok]) if ok.any() else None
        row["obs_v_ms"] = float(np.abs(s["uav"][ok, S_V] - truth[ok, S_V]).max() * mpu) if ok.any() else None
        row["obs_tgt_m"] = _pos_err_m(s["tgt"], ttruth, mpu)
        if k < len(env["uav"]):
            row["div_m"] = _pos_err_m(truth, env["uav"][k], mpu)
            row["div_deg"] = _psi_err_deg(truth, env["uav"][k])
            row["div_tgt_m"] = _pos_err_m(ttruth, env["tgt"][k], mpu)
            row["gap_env_m"] = _min_gap(env["uav"][k], env["obst"], mission.uav.radius) * mpu
        row["gap_wire_m"] = _min_gap(truth, wire["obstacles"], mission.uav.radius) * mpu
        if s["act"] is not None and k < len(env["act"]):
            row["act_diff"] = float(np.abs(s["act"] - env["act"][k]).max())
        if s["act"] is None:
            rows.append(row)
            continue
        # when did the SITL fly this decision's setpoint? (first tick at or after t_k whose
        # guidance heading and speed are the decision's; None if it equals the previous one)
        n = len(truth)
        delays = []
        prev = ws[ws.index(s) - 1]["sp"] if ws.index(s) > 0 else None
        for i in range(n):
            psi_c, v_c = s["sp"][i, 0], s["sp"][i, 1]
            if prev is not None and abs(wrap_angle(prev[i, 0] - psi_c)) < 1e-4 and abs(prev[i, 1] - v_c) < 1e-6:
                continue
            for jj in range(j, min(j + 200, len(tick_t))):
                sp = tk["sp"][jj, i]
                if abs(wrap_angle(sp[0] - psi_c)) < 2e-4 and abs(sp[1] - v_c) < 1e-5:
                    # sp[jj] drove the step that ended at tick_t[jj]: it began at tick_t[jj] - h
                    delays.append((tick_t[jj] - (tick_t[1] - tick_t[0]) - t) * 1e3)
                    break
            else:
                delays.append(math.inf)
        row["apply_ms"] = max(delays) if delays else None
        row["apply_ms_mean"] = float(np.mean(delays)) if delays else None
        j1 = at(t + dt)
        if j1 is not None:
            pred = truth.copy()
            for i in range(n):  # the setpoint sent: the action through the shield
                step_one(pred[i], s["sp"][i, 0], s["sp"][i, 1], mission.world.altitude, lim, dt)
            row["model_m"] = _pos_err_m(tk["uav"][j1], pred, mpu)
            row["model_deg"] = _psi_err_deg(tk["uav"][j1], pred)
        rows.append(row)
    return rows


COLS = ["k", "t", "div_m", "div_deg", "obs_m", "obs_deg", "obs_v_ms", "obs_tgt_m", "div_tgt_m",
        "apply_ms", "model_m", "model_deg", "act_diff", "gap_env_m", "gap_wire_m"]


def table(rows: list[dict], every: int = 1) -> str:
    def f(x):
        if x is None:
            return "-"
        if isinstance(x, float):
            return "inf" if math.isinf(x) else f"{x:.3f}" if abs(x) < 100 else f"{x:.1f}"
        return str(x)
    out = [" ".join(f"{c:>9}" for c in COLS)]
    for r in rows[::every]:
        out.append(" ".join(f"{f(r.get(c)):>9}" for c in COLS))
    return "\n".join(out)


def summary(rows: list[dict], env: dict, wire: dict) -> dict:
    def stat(name, fn=np.mean):
        xs = [r[name] for r in rows if r.get(name) is not None and math.isfinite(r[name])]
        return round(float(fn(xs)), 4) if xs else None
    first = next((r["k"] for r in rows if (r.get("div_m") or 0) > 1.0), None)
    rep = wire["report"]
    eo, wo = np.asarray(env["obst"]), np.asarray(wire["obstacles"])
    mpu = wire.get("mpu", 250.0)
    obst = (None if eo.shape != wo.shape or not len(eo) else
            {"centre_m_max": round(float(np.hypot(*(eo[:, :2] - wo[:, :2]).T).max() * mpu), 4),
             "radius_m_max": round(float(np.abs(eo[:, 2] - wo[:, 2]).max() * mpu), 4)})
    return {"env": {"outcome": env["outcome"], "steps": env["steps"]},
            "wire": {"outcome": rep.get("outcome"), "steps": rep.get("steps")},
            "obstacles_env_vs_fence": obst if obst is not None else "count differs",
            "first_step_div_over_1m": first,
            "sitl_failsafes": wire.get("failsafes", []),
            "apply_ms_mean": stat("apply_ms_mean"), "apply_ms_max": stat("apply_ms", np.max),
            "obs_m_mean": stat("obs_m"), "obs_m_max": stat("obs_m", np.max),
            "obs_deg_mean": stat("obs_deg"), "obs_deg_max": stat("obs_deg", np.max),
            "obs_tgt_m_max": stat("obs_tgt_m", np.max),
            "model_m_mean": stat("model_m"), "model_m_max": stat("model_m", np.max),
            "model_deg_mean": stat("model_deg"), "model_deg_max": stat("model_deg", np.max)}


def main(argv: list[str] | None = None) -> int:
    import json
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--mission", default="s4")
    p.add_argument("--policy", default="s4.pt")
    p.add_argument("--episode", type=int, default=0, help="episode i of the set")
    p.add_argument("--episodes", type=int, default=1, help="the set's size N (eval --episodes N)")
    p.add_argument("--seed", type=int, default=None, help="the set's seed (default: the mission's)")
    p.add_argument("--speedup", type=float, default=10.0)
    p.add_argument("--profile", default="ardupilot", choices=["ardupilot", "px4"])
    p.add_argument("--every", type=int, default=1, help="print every n-th step")
    p.add_argument("--json", help="write rows + summary to this file")
    p.add_argument("--no-lockstep", action="store_true", help="free-running decisions (no SITL hold)")
    p.add_argument("--direct", action="store_true",
                   help="SITL guided response 'direct' (step_one at 50 Hz) instead of the env's step")
    a = p.parse_args(argv)
    m = load_mission(a.mission)
    env = env_trace(m, a.policy, a.episode, a.episodes, a.seed)
    wire = wire_trace(a.mission, a.policy, a.episode, a.episodes, a.seed, a.speedup, a.profile,
                      guided_response="direct" if a.direct else "env", lockstep=not a.no_lockstep)
    rows = compare(m, env, wire)
    print(table(rows, a.every))
    sm = summary(rows, env, wire)
    print(json.dumps(sm, indent=1))
    if a.json:
        with open(a.json, "w") as fh:
            json.dump({"rows": rows, "summary": sm}, fh, default=float)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
