"""How far an actor flies from its potential field, by distance to the nearest obstacle.

    .venv/bin/python tools/field_distance.py --mission s5 --policy s5.pt --episodes 200

Flies the actor (env seed 7 unless ``--seed``) and at every UAV-step compares its action
with the field's own setpoint ``F/max(|F|, 1)`` (the apf expert's action, what Critic2's
velocity form pulls toward): the mean and 90th percentile of ``‖a − F̂‖`` and the median
heading difference, in bins of the observation's ``obstacle0.gap`` (/ L).
"""

from __future__ import annotations


import numpy as np
from _policy import parse

from uavbridge.sim.apf import apf_action
from uavbridge.sim.env import UavEnv
from uavbridge.sim.obs_spec import OBS_OFF

BINS = ((-1.0, 0.05), (0.05, 0.1), (0.1, 0.2), (0.2, 0.4), (0.4, np.inf))


def main() -> None:
    a, m, policy = parse(__doc__, "s5.pt", 200)
    env = UavEnv(m, num_envs=a.episodes, seed=a.seed, with_force=True)
    obs = env.obs  # episode 0 of each env: eval's set (reset() would draw the next)
    gaps, dist, dpsi = [], [], []
    # finished envs restart at once, so every step is a UAV-step of some episode
    for _ in range(m.world.max_steps):
        want = apf_action(env.force.copy())
        act = policy(obs, env)
        gaps.append(np.where(obs[..., OBS_OFF] > 0, obs[..., OBS_OFF + 3], np.inf).ravel())
        dist.append(np.linalg.norm(act - want, axis=-1).ravel())
        turn = np.arctan2(act[..., 1], act[..., 0]) - np.arctan2(want[..., 1], want[..., 0])
        dpsi.append(np.degrees(np.abs(np.angle(np.exp(1j * turn)))).ravel())
        obs, *_ = env.step(act)
    g, d, h = (np.concatenate(x) for x in (gaps, dist, dpsi))
    print(f"{a.mission} · {a.policy} · {a.episodes} envs × {m.world.max_steps} steps · "
          f"seed {a.seed}")
    for lo, hi in BINS:
        k = (g >= lo) & (g < hi)
        if k.any():
            print(f"  gap [{lo:.2f}, {hi:.2f})  n {k.sum():7d}  ‖a − F̂‖ mean {d[k].mean():.3f}"
                  f"  p90 {np.quantile(d[k], 0.9):.3f}  heading diff median "
                  f"{np.median(h[k]):4.1f}°")


if __name__ == "__main__":
    main()
