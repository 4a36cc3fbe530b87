"""Where a policy's collisions happen: UAV–obstacle or UAV–UAV, in transit or at a ring.

    .venv/bin/python bench/collision_kinds.py --mission s5 --policy s5.pt --episodes 500

Runs one batch of episodes (env seed 7 unless ``--seed``, the eval set) and classes each
episode that ends in a collision by the state one step before it: the nearer of (closest
UAV pair's gap, closest UAV–obstacle surface gap) names the kind, and "ring" means that
UAV was within ring.outer + 0.1 of a target. Rates are per episode. A diagnostic, not a
test: the classing is geometric and approximate (the env reports only *that* a UAV hit).
"""

from __future__ import annotations

import argparse
from collections import Counter

import numpy as np
import torch

from uavbridge.mission import load_mission
from uavbridge.policies.common import load_policy, resolve_policy_path
from uavbridge.sim.apf import apf_action
from uavbridge.sim.env import UavEnv


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mission", default="s5")
    ap.add_argument("--policy", default="apf", help="a checkpoint, or apf")
    ap.add_argument("--episodes", type=int, default=500)
    ap.add_argument("--seed", type=int, default=7)
    a = ap.parse_args()
    torch.set_num_threads(1)
    m = load_mission(a.mission)
    env = UavEnv(m, num_envs=a.episodes, seed=a.seed, with_force=True)
    obs = env.obs  # episode 0 of each env: eval's set (reset() would draw the next)
    actor = None if a.policy == "apf" else load_policy(resolve_policy_path(a.policy), m)[0]
    r_uav = m.uav.radius
    alive = np.ones(a.episodes, bool)
    kinds: Counter = Counter()
    for _ in range(m.world.max_steps):
        u, tg = env.uav[:, :, :2].copy(), env.tgt[:, :, :2].copy()
        ob, ok = env.obst.copy(), env.obst_ok.copy()
        if actor is None:
            act = apf_action(env.force.copy())
        else:
            with torch.no_grad():
                act = actor(torch.from_numpy(np.ascontiguousarray(obs))).numpy()
        obs, _, done, info = env.step(act)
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
