"""How much of a windy ``eval`` is the gust path: the same episodes flown again with each
vehicle's gust noise re-keyed, next to the episodes as ``eval`` flies them.

    .venv/bin/python tools/gust_paths.py --mission s4 --policy policies/s4_real.pt --episodes 200

Each path keeps every episode's world, realism draw and initial gust state (the reset's)
and changes only the gust filters' later noise: the spread of success over paths, and how
many episodes end differently from the first path, is what the gust realization alone
decides. The SITL draws its gusts every tick, the env once a decision, so a flight over
the wire meets another path of the same process; its gap to ``eval`` reads against this
spread (docs/sitl.md, Reality gap).
"""

from __future__ import annotations

import argparse

import numpy as np
import torch

from uavbridge.mission import load_mission
from uavbridge.policies.registry import env_policy
from uavbridge.sim.env import UavEnv
from uavbridge.sitl.physics import with_wind

# odd 64-bit constants (splitmix64's): each a different gust stream for every vehicle
SALTS = (0, 0x9E3779B97F4A7C15, 0xD1B54A32D192ED03, 0x94D049BB133111EB, 0xBF58476D1CE4E5B9,
         0x2545F4914F6CDD1D, 0x5851F42D4C957F2D, 0x14057B7EF767814F, 0xDA942042E4DD58B5)


def fly_path(m, fly, episodes: int, seed: int, salt: int) -> tuple[np.ndarray, np.ndarray]:
    """(success, collision) per episode, episode e in env e, its gusts re-keyed by ``salt``."""
    env = UavEnv(m, num_envs=episodes, seed=seed,
                 with_force=bool(getattr(fly, "needs_force", False)))  # apf flies the field
    # the wind streams the reset drew from (sim/env_vehicle.py ``Real.keys[..., 0]``); a
    # diagnostic's reach into them, not an API: the env's worlds are fixed by the seed
    env._real.keys[:, :, 0] ^= np.uint64(salt)
    out, hit, obs = np.full(episodes, -1), np.zeros(episodes, bool), env.obs
    while (out < 0).any():
        obs, _, done, info = env.step(fly(obs, env))
        hit |= info["collision"] & (out < 0)
        for e in np.flatnonzero(done & (out < 0)):
            out[e] = int(info["success"][e])
    return out.astype(bool), hit


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mission", default="s4")
    ap.add_argument("--policy", default="policies/s4_real.pt")
    ap.add_argument("--episodes", type=int, default=200)
    ap.add_argument("--seed", type=int, default=2026, help="the reality gap's set (docs/sitl.md)")
    ap.add_argument("--wind", type=float, default=5.0, help="mean wind, m/s")
    ap.add_argument("--gusts", type=float, default=1.5, help="Dryden σ, m/s")
    ap.add_argument("--paths", type=int, default=5, choices=range(2, len(SALTS) + 1),
                    metavar=f"2..{len(SALTS)}")
    a = ap.parse_args()
    torch.set_num_threads(1)
    m = with_wind(load_mission(a.mission), a.wind, None, a.gusts)
    fly = env_policy(a.policy, m, seed=a.seed)[0]
    print(f"# {m.name} · {a.policy} · {a.episodes} episodes, seed {a.seed}, "
          f"{a.wind:g} m/s + {a.gusts:g} m/s gusts, shield on")
    print("| gust path | success | collisions | ends differently from path 0 |\n"
          "| --- | --- | --- | --- |")
    rates, base = [], None
    for k, salt in enumerate(SALTS[:a.paths]):
        s, c = fly_path(m, fly, a.episodes, a.seed, salt)
        base = s if base is None else base
        diff = "–" if k == 0 else f"{(s != base).mean():.3f}"
        rates.append(s.mean())
        print(f"| {k}{' (eval’s)' if k == 0 else ''} | {s.mean():.3f} | {c.mean():.3f} | {diff} |",
              flush=True)
    r = np.array(rates)
    print(f"success over paths: mean {r.mean():.3f}, sd {r.std(ddof=1):.3f}, "
          f"range {r.min():.3f}–{r.max():.3f}")


if __name__ == "__main__":
    main()
