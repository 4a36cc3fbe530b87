"""Parity: ``fly`` over MAVLink against the SITL vs ``eval`` in the env, same worlds.

The SITL builds its world as the env's env 0, episode 0 of ``--seed s``; so episode ``s``
here is ``evaluate(mission, policy, 1, seed=s)`` in the env, and ``fly --seed s`` against a
SITL started with ``--seed s --start air`` (its scenario reset restarts that world at the
env's initial state, and the flight is in lockstep). :func:`run_parity_set` compares ``fly --episodes N --seed S`` (the SITL's
scenario reset) with ``eval --episodes N --seed S`` instead. Per-episode outcomes of both are returned, so a mismatch can be traced.
"""

from __future__ import annotations

import argparse
import sys
import time

from uavbridge.mission import load_mission


def env_policy(mission, policy: str, strict_mission: bool = True):
    """The env-side policy of ``eval``: ``apf`` or a checkpoint's actor (``strict_mission``
    False: any mission, as ``--any-mission``)."""
    from uavbridge.policies.registry import env_policy as registered
    return registered(policy, mission, strict_mission=strict_mission)[0]


def env_episode(mission, policy: str, seed: int) -> dict:
    from uavbridge.sim.rollout import evaluate
    r = evaluate(mission, env_policy(mission, policy), 1, seed, fidelity="env")  # the twin's
    out = ("success" if r.success_rate else "collision" if r.collision_rate else
           "out_of_bounds" if r.out_of_bounds_rate else "timeout")
    return {"outcome": out, "steps": int(r.mean_steps)}


def fly_episode(mission_name: str, policy: str, seed: int, speedup: float,
                profile: str = "ardupilot") -> dict:
    from uavbridge.sitl.thread import SitlThread
    from uavbridge.commands.fly import fly
    m = load_mission(mission_name)
    st = SitlThread(n=m.uav.count, mission=mission_name, profile=profile, speedup=speedup,
                    seed=seed, start="air", handshake_speedup=1.0, fidelity="env")
    # --seed s: the SITL's scenario reset to episode 0 of seed s (the same world, restarted
    # at the env's initial state) and lockstep, as `fly --episodes 1 --seed s`
    fa = argparse.Namespace(mission=mission_name, profile="auto", connect=st.connect, rate=10.0,
                            log=None, episodes=1, seed=seed, end="loiter", signing_key_file=None,
                            heartbeat_timeout=10.0, any_mission=False)
    r = fly(fa, policy, vehicles=st)["reports"][0]
    return {"outcome": r["outcome"], "steps": r["steps"], "latency_ms": r["latency_ms"],
            "handover_t": r.get("handover_t")}


def run_parity(mission_name: str, policy: str, seeds: list[int], speedup: float,
               profile: str = "ardupilot", verbose: bool = False) -> dict:
    sys.setswitchinterval(0.0005)  # SITL thread and bridge share the GIL: switch often
    m = load_mission(mission_name)
    rows = []
    for s in seeds:
        t = time.monotonic()
        e = env_episode(m, policy, s)
        f = fly_episode(mission_name, policy, s, speedup, profile)
        rows.append({"seed": s, "env": e, "fly": f})
        if verbose:
            print(f"seed {s:>3}: env {e['outcome']:<13} {e['steps']:>4}  fly {f['outcome']:<13} "
                  f"{f['steps']:>4}  ({time.monotonic() - t:.1f}s)", flush=True)
    n = len(rows)
    se = sum(r["env"]["outcome"] == "success" for r in rows) / n
    sf = sum(r["fly"]["outcome"] == "success" for r in rows) / n
    agree = sum(r["env"]["outcome"] == r["fly"]["outcome"] for r in rows) / n
    return {"mission": mission_name, "policy": policy, "episodes": n, "speedup": speedup,
            "eval_success": se, "fly_success": sf, "gap_points": round(100 * (sf - se), 1),
            "outcome_agreement": agree, "rows": rows}


def env_outcomes(mission, policy: str, episodes: int, seed: int,
                 strict_mission: bool = True, fidelity: str = "env") -> list[str]:
    """Per-episode outcomes of ``eval --episodes N --seed S`` (N ≤ 1024: episode i = env i)."""
    from uavbridge.sim.env import UavEnv
    env = UavEnv(mission, num_envs=episodes, seed=seed, with_force=policy == "apf",
                 fidelity=fidelity)
    return first_outcomes(env, env_policy(mission, policy, strict_mission))


def first_outcomes(env, act) -> list[str]:
    """The outcome of each env's first episode under policy ``act``: with one env per
    episode (≤ 1024, ``evaluate``'s single round), env i's is ``eval``'s episode i."""
    import numpy as np

    from uavbridge.sim.rollout import MAX_ENVS
    if env.num_envs > MAX_ENVS:
        raise ValueError(f"per-episode outcomes need episodes ≤ {MAX_ENVS}")
    out: list[str | None] = [None] * env.num_envs
    while any(o is None for o in out):
        _, _, done, info = env.step(act(env.obs, env))
        for e in np.flatnonzero(done):
            if out[e] is None:
                out[e] = ("success" if info["success"][e] else "collision" if info["collision"][e]
                          else "out_of_bounds" if info["out_of_bounds"][e] else "timeout")
    return out


def pooled_latency(per_episode: list[dict | None]) -> dict | None:
    """The bridge's decision latency (telemetry in → setpoints out, wall ms) over a set: the
    median of the episodes' medians and the worst episode's p99. Free-running, a setpoint
    acts that much × the speedup later in sim time than eval's link delay alone."""
    lat = [x for x in per_episode if x]
    if not lat:
        return None
    return {"p50": round(float(sorted(x["p50"] for x in lat)[len(lat) // 2]), 3),
            "p99": round(max(x["p99"] for x in lat), 3), "episodes": len(lat)}


def run_parity_set(mission_name: str, policy: str, episodes: int, seed: int, speedup: float,
                   profile: str = "ardupilot", lockstep: bool = True, sitl: dict | None = None,
                   any_mission: bool = False, judge: str = "truth") -> dict:
    """``fly --episodes N --seed S`` (one in-process SITL, its scenario reset per episode)
    vs ``eval --episodes N --seed S``: the same episode set, summary figures compared.
    ``sitl``: further :class:`SitlOptions` (default the env twin, ``fidelity="env"``);
    ``any_mission``: fly a checkpoint on a mission other than its own (both sides);
    ``judge``: the flight's steps judged on the SITL's true states (``truth``, as eval judges)
    or on the telemetry (``telemetry``, as ``fly`` against any other vehicle)."""
    from uavbridge.sitl.physics import with_wind
    from uavbridge.sitl.thread import SitlThread
    from uavbridge.commands.fly import fly
    from uavbridge.sim.rollout import evaluate
    sys.setswitchinterval(0.0005)
    m = load_mission(mission_name)
    strict = not any_mission
    sitl = {"fidelity": "env", **(sitl or {})}
    # the vehicle and the weather the SITL flies (its --wind / --gusts fix the mission's)
    em = with_wind(m, sitl.get("wind"), sitl.get("wind_dir"), sitl.get("gusts"))
    e = evaluate(em, env_policy(m, policy, strict), episodes, seed, fidelity=sitl["fidelity"])
    st = SitlThread(n=m.uav.count, mission=mission_name, profile=profile, speedup=speedup,
                    seed=seed, start="air", handshake_speedup=1.0,
                    keep_truth=judge == "truth", **sitl)
    fa = argparse.Namespace(mission=mission_name, profile="auto", connect=st.connect, rate=10.0,
                            log=None, episodes=episodes, seed=seed, end="loiter",
                            signing_key_file=None, heartbeat_timeout=10.0, any_mission=any_mission,
                            no_lockstep=not lockstep, judge=judge)
    wall0 = time.monotonic()
    flown = fly(fa, policy, vehicles=st)
    f = flown["summary"]
    wall, sim_s = time.monotonic() - wall0, st.sitl.clock.sim_time
    eo = (env_outcomes(em, policy, episodes, seed, strict, sitl["fidelity"])
          if episodes <= 1024 else None)
    return {"mission": mission_name, "policy": policy, "episodes": episodes, "seed": seed,
            "speedup": speedup, "judge": judge,
            "truth_missed": sum(r.get("truth_missed", 0) for r in flown["reports"]),
            "eval_success": e.success_rate, "fly_success": f["success_rate"],
            "gap_points": round(100 * (f["success_rate"] - e.success_rate), 1),
            "eval_mean_steps": e.mean_steps, "fly_mean_steps": f["mean_steps"],
            "fly_outcomes": f["outcomes"], "eval_outcomes": eo,
            "eval": e.summary(), "fly": f, "wall_s": wall, "sitl_sim_s": sim_s,
            "fly_latency_ms": pooled_latency([r.get("latency_ms") for r in flown["reports"]]),
            "outcome_agreement": None if eo is None else
            sum(a == b for a, b in zip(eo, f["outcomes"])) / len(eo)}
