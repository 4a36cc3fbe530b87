"""The gust path's share of a windy ``eval``: the same episodes flown with each vehicle's
gust noise re-keyed.

A path keeps every episode's world, realism draw and initial gust state (the reset's) and
changes only the gust filters' later noise. The SITL advances its gusts every tick and the
env once a decision, from the same Dryden process (``sim/wind.py``), so a flight over the
wire meets another path of the same weather: its gap to ``eval`` reads against the spread
of ``eval`` over paths (``bench/reality_gap.py --gust-paths``, ``tools/gust_paths.py``).
"""

from __future__ import annotations

import numpy as np

from uavbridge.harness.parity import first_outcomes
from uavbridge.mission import Mission
from uavbridge.sim.env import UavEnv

# odd 64-bit constants (splitmix64's and PCG's multipliers): path k's salt for every stream
SALTS = (0, 0x9E3779B97F4A7C15, 0xD1B54A32D192ED03, 0x94D049BB133111EB, 0xBF58476D1CE4E5B9,
         0x2545F4914F6CDD1D, 0x5851F42D4C957F2D, 0x14057B7EF767814F, 0xDA942042E4DD58B5)


def fly_path(m: Mission, fly, episodes: int, seed: int, salt: int) -> tuple[np.ndarray, np.ndarray]:
    """(success, collision) per episode, episode e in env e (``eval``'s episode e of ``seed``),
    its gusts re-keyed by ``salt`` (0: ``eval``'s own path)."""
    env = UavEnv(m, num_envs=episodes, seed=seed,
                 with_force=bool(getattr(fly, "needs_force", False)))  # apf flies the field
    # the wind streams the reset drew from (sim/env_vehicle.py ``Real.keys[..., 0]``): the
    # reset's draws stand, every later gust step reads the salted key
    env._real.keys[:, :, 0] ^= np.uint64(salt)
    out = np.array(first_outcomes(env, fly))
    return out == "success", out == "collision"


def path_spread(m: Mission, fly, episodes: int, seed: int, paths: int) -> dict:
    """Success over ``paths`` gust paths (path 0 is ``eval``'s): per-path rates, their mean,
    sd, range, and each later path's share of episodes ending otherwise than on path 0."""
    if not 2 <= paths <= len(SALTS):
        raise ValueError(f"paths must be in 2..{len(SALTS)}, got {paths}")
    rates, colls, differ, base = [], [], [], None
    for salt in SALTS[:paths]:
        s, c = fly_path(m, fly, episodes, seed, salt)
        if base is None:
            base = s
        else:
            differ.append(float((s != base).mean()))
        rates.append(float(s.mean()))
        colls.append(float(c.mean()))
    r = np.array(rates)
    return {"paths": paths, "success": rates, "collision": colls, "differ_from_0": differ,
            "mean": float(r.mean()), "sd": float(r.std(ddof=1)), "min": float(r.min()),
            "max": float(r.max())}
