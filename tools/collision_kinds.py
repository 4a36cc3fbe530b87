"""Where a policy's collisions happen: UAV–obstacle or UAV–UAV, in transit or at a ring.

    .venv/bin/python tools/collision_kinds.py --mission s5 --policy s5.pt --episodes 500

Runs one batch of episodes (env seed 7 unless ``--seed``, the eval set) and classes each
episode that ends in a collision by the state one step before it: the nearer of (closest
UAV pair's gap, closest UAV–obstacle surface gap) names the kind, and "ring" means that
UAV was within ring.outer + 0.1 of a target. Rates are per episode. A diagnostic, not a
test: the classing is geometric and approximate (the env reports only *that* a UAV hit).
"""

from __future__ import annotations

from collections import Counter

import numpy as np
from _policy import parse

from uavbridge.sim.env import UavEnv


def main() -> None:
    a, m, policy = parse(__doc__, "apf", 500)
    env = UavEnv(m, num_envs=a.episodes, seed=a.seed, with_force=a.policy == "apf")
    obs = env.obs  # episode 0 of each env: eval's set (reset() would draw the next)
    r_uav = m.uav.radius
    alive = np.ones(a.episodes, bool)
    kinds: Counter = Counter()
    for _ in range(m.world.max_steps):
        u, tg = env.uav[:, :, :2].copy(), env.tgt[:, :, :2].copy()
        ob, ok = env.obst.copy(), env.obst_ok.copy()
        obs, _, done, info = env.step(policy(obs, env))
        for e in np.nonzero(done & alive & info["collision"])[0]:
            n = u.shape[1]
            uu = np.linalg.norm(u[e, :, None] - u[e, None], axis=-1) - 2 * r_uav + np.eye(n) * 9
            uo = (np.linalg.norm(u[e, :, None] - ob[e, None, :, :2], axis=-1)
                  - ob[e, None, :, 2] - r_uav)[:, ok[e]]
            go = uo.min() if uo.size else 9.0
            kind = "uav" if uu.min() < go else "obstacle"
            i = int(np.argmin(uu.min(1) if kind == "uav" else uo.min(1)))
            near = np.linalg.norm(u[e, i] - tg[e], axis=-1).min() < m.task.ring.outer + 0.1
            kinds[(kind, "ring" if near else "transit")] += 1
        alive &= ~done
        if not alive.any():
            break
    print(f"{a.mission} · {a.policy} · {a.episodes} episodes · seed {a.seed}")
    for (kind, where), k in sorted(kinds.items()):
        print(f"  UAV–{kind:8s} {where:8s} {k / a.episodes:.3f}")
    print(f"  all collisions     {sum(kinds.values()) / a.episodes:.3f}")


if __name__ == "__main__":
    main()
