"""How much of a policy's loss to the position and link delays a forward prediction of its
observation would win back: the policy flies the observation led by ``τ`` seconds.

    .venv/bin/python tools/lead_probe.py --mission missions/variants/s4_calm.yaml \\
        --policy s4_real.pt --episodes 200 --leads 0,0.3,0.425,0.6

A probe, not the product: the env and the bridge give the policy the sensed state, whose
position is on average ``gps_lag + ½ fix period`` old when the decision is made, and whose
setpoint acts ``setpoint_delay + ½ jitter`` later (the mission's ``sensors:`` ranges, middle
of each; ``expected`` below). Led by ``τ``, the own position and the walls move along the
own velocity (heading × speed: calm air), every neighbour along its own velocity, targets
(sent as truth) by the setpoint delay only, obstacles stay. Slots are not re-sorted.
"""

from __future__ import annotations

import argparse

import numpy as np
import torch

from uavbridge.mission import Mission, load_mission
from uavbridge.mission_realism import Sensors
from uavbridge.policies.registry import env_policy
from uavbridge.seeds import HELD_OUT_SEED
from uavbridge.sim.obs_spec import (
    K_OBSTACLES, K_TARGETS, K_UAVS, OBS_OFF, OBS_W, OBSTACLE, OWN, OWN_OFF, TARGET, TGT_OFF,
    TGT_W, UAV, UAV_OFF, UAV_W,
)
from uavbridge.sim.rollout import evaluate


def _at(fields, off: int = 0) -> dict[str, int]:
    return {f.name: off + i for i, f in enumerate(fields)}


_O, _T, _U, _B = _at(OWN, OWN_OFF), _at(TARGET), _at(UAV), _at(OBSTACLE)


def expected_delays(m: Mission) -> tuple[float, float]:
    """→ (own-state age at the instant a setpoint acts, the setpoint's delay), seconds."""
    s = m.sensors or Sensors()

    def mid(r) -> float:
        return 0.5 * (r.min + r.max) * 1e-3
    sp = mid(s.setpoint_delay_ms) + 0.5 * s.decision_jitter_ms * 1e-3
    return mid(s.gps_lag_ms) + 0.5 / s.gps_rate_hz + sp, sp


def lead(obs: np.ndarray, m: Mission, tau: float, tau_target: float) -> np.ndarray:
    """``obs`` [..., OBS_DIM] led by ``tau`` (own state, neighbours) and ``tau_target``;
    no lead is ``obs`` itself (recomputed distances would differ in the last bit)."""
    if tau == 0.0 and tau_target == 0.0:
        return obs
    o = obs.copy()
    L, vmax = m.extent, m.uav.max_speed
    sp = o[..., _O["speed"]] * vmax
    sx, sy = o[..., _O["cos_psi"]] * sp * tau / L, o[..., _O["sin_psi"]] * sp * tau / L
    o[..., _O["x"]] += sx
    o[..., _O["y"]] += sy
    o[..., _O["wall_xmin"]] += sx
    o[..., _O["wall_xmax"]] -= sx
    o[..., _O["wall_ymin"]] += sy
    o[..., _O["wall_ymax"]] -= sy
    for b in range(TGT_OFF, TGT_OFF + K_TARGETS * TGT_W, TGT_W):
        p = o[..., b + _T["present"]]
        dx, dy = b + _T["dx"], b + _T["dy"]
        o[..., dx] += p * (o[..., b + _T["vx"]] * vmax * tau_target / L - sx)
        o[..., dy] += p * (o[..., b + _T["vy"]] * vmax * tau_target / L - sy)
        o[..., b + _T["dist"]] = p * np.hypot(o[..., dx], o[..., dy])
    for b in range(UAV_OFF, UAV_OFF + K_UAVS * UAV_W, UAV_W):
        # both ends led: the offset moves by the relative velocity
        p = o[..., b + _U["present"]]
        dx, dy = b + _U["dx"], b + _U["dy"]
        o[..., dx] += p * o[..., b + _U["dvx"]] * vmax * tau / L
        o[..., dy] += p * o[..., b + _U["dvy"]] * vmax * tau / L
        o[..., b + _U["dist"]] = p * np.hypot(o[..., dx], o[..., dy])
    for b in range(OBS_OFF, OBS_OFF + K_OBSTACLES * OBS_W, OBS_W):
        p = o[..., b + _B["present"]]
        dx, dy = b + _B["dx"], b + _B["dy"]
        d0 = np.hypot(o[..., dx], o[..., dy])
        o[..., dx] -= p * sx
        o[..., dy] -= p * sy
        o[..., b + _B["gap"]] += p * (np.hypot(o[..., dx], o[..., dy]) - d0)
    return o


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mission", default="missions/variants/s4_calm.yaml")
    ap.add_argument("--policy", default="s4_real.pt", help="a checkpoint")
    ap.add_argument("--episodes", type=int, default=200)
    ap.add_argument("--seed", type=int, default=HELD_OUT_SEED)
    ap.add_argument("--leads", default="0,0.3,0.425,0.6", help="own-state leads τ, seconds")
    a = ap.parse_args()
    torch.set_num_threads(1)
    m = load_mission(a.mission)
    fly = env_policy(a.policy, m, seed=a.seed)[0]
    tau_exp, tau_sp = expected_delays(m)
    print(f"# {m.name} ({a.mission}) · {a.policy} · {a.episodes} episodes, seed {a.seed}, "
          f"shield on · expected own lead {tau_exp:.3f} s, target lead {tau_sp:.3f} s")
    print("| own lead τ (s) | success | collisions | timeouts | step cost |\n"
          "| --- | --- | --- | --- | --- |")
    for tau in (float(t) for t in a.leads.split(",")):
        def act(obs, env, tau=tau):
            return fly(lead(obs, m, tau, tau_sp if tau > 0 else 0.0), env)
        r = evaluate(m, act, a.episodes, a.seed).summary()
        cost = "–" if r["avg_step_cost"] is None else f"{r['avg_step_cost']:.1f}"
        print(f"| {tau:g} | {r['success_rate']:.3f} | {r['collision_rate']:.3f} | "
              f"{r['timeout_rate']:.3f} | {cost} |", flush=True)


if __name__ == "__main__":
    main()
