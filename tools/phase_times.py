"""Where a policy's step cost goes: transit (every UAV inside a ring band) vs formation.

    .venv/bin/python tools/phase_times.py --mission s5 --policy s5.pt --episodes 500

Runs one batch of episodes (env seed 7 unless ``--seed``, the eval set). Over the
successful episodes it prints the mean step cost, the step at which each UAV first came
within ``ring.outer`` of a target (mean over UAVs, and the last UAV's), the step from
which every UAV was inside some target's band, and what is left after that (spacing the
slots plus the ``hold_steps``). A diagnostic, not a test.
"""

from __future__ import annotations


import numpy as np
from _policy import parse

from uavbridge.sim.env import UavEnv


def main() -> None:
    a, m, policy = parse(__doc__, "apf", 500)
    E = a.episodes
    env = UavEnv(m, num_envs=E, seed=a.seed, with_force=a.policy == "apf")
    rin, rout = m.task.ring.inner, m.task.ring.outer
    obs = env.obs  # episode 0 of each env: eval's set (reset() would draw the next)
    arrive = np.full((E, env.num_uavs), -1)   # first step within ring.outer of a target
    in_band = np.full(E, -1)                  # first step with every UAV inside a band
    alive, success, length = np.ones(E, bool), np.zeros(E, bool), np.zeros(E, int)
    for t in range(m.world.max_steps):
        d = np.linalg.norm(env.uav[:, :, None, :2] - env.tgt[:, None, :, :2], axis=-1).min(-1)
        arrive[(arrive < 0) & (d <= rout) & alive[:, None]] = t
        in_band[(in_band < 0) & ((d >= rin) & (d <= rout)).all(-1) & alive] = t
        obs, _, done, info = env.step(policy(obs, env))
        end = done & alive
        success[end], length[end] = info["success"][end], t + 1
        alive &= ~done
        if not alive.any():
            break
    s = success & (in_band >= 0)
    print(f"{m.name} · {a.policy} · {E} episodes · seed {a.seed}: success {success.mean():.3f}")
    print(f"  step cost {length[success].mean():.1f}; UAV arrival (within ring.outer) mean "
          f"{arrive[success].mean():.1f}, last UAV {arrive[success].max(1).mean():.1f}; "
          f"all in a band {in_band[s].mean():.1f}; then {(length[s] - in_band[s]).mean():.1f} "
          f"more (slot spacing + {m.task.hold_steps} hold steps)")


if __name__ == "__main__":
    main()
