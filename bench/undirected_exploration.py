"""How often action noise alone completes a mission: the success signal an on-policy
learner (MAPPO, IPPO) must sample before its gradient can point at the formation.

    .venv/bin/python bench/undirected_exploration.py [--missions p3,p4,s3] \
        [--episodes 20000] [--sigmas 0.61,1.2]

No learning: each row flies one fixed policy for ``--episodes`` episodes of env seed
20 000 (neither a training nor an evaluation seed) in the training world (``fidelity
real``: the fixed-wing missions' randomized realistic vehicle; point masses as they are),
shield off, as the learners train. Policies: ``uniform`` — actions uniform in [−1, 1];
``gauss σ`` — N(0, σ²) clipped to [−1, 1], which is MAPPO's and IPPO's policy before any
update (their actor's output layer starts at gain 0.01, so its mean starts near 0; σ = 0.61
is ``log_std_init`` −0.5) and, at σ = 1.2, where their σ ends on p3 after 15 min under the
entropy bonus. ``apf`` — the potential-field expert (deterministic, the prior MCDDPG,
``mappo_shaped`` and ``mappo_bc`` get) for scale. Prints successes / episodes, the 95 %
Wilson interval and the failure mix.
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def gauss_policy(sigma: float, seed: int):
    rng = np.random.default_rng(seed)

    def act(obs, env):
        a = rng.normal(0.0, sigma, (env.num_envs, env.num_uavs, 2))
        return np.clip(a, -1.0, 1.0).astype(np.float32)
    return act


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--missions", default="p3,p4,s3")
    ap.add_argument("--episodes", type=int, default=20_000)
    ap.add_argument("--sigmas", default="0.61,1.2")
    ap.add_argument("--seed", type=int, default=20_000)
    a = ap.parse_args()
    from uavbridge.mission import load_mission
    from uavbridge.sim.rollout import apf_policy, evaluate, random_policy

    print(f"{'mission':8} {'policy':11} {'successes':>14} {'rate (95 % CI)':>28} "
          f"{'collision':>9} {'out':>6} {'timeout':>7} {'s':>6}")
    for name in a.missions.split(","):
        mission = load_mission(name)
        rows = [("uniform", random_policy(a.seed), a.episodes)]
        rows += [(f"gauss {s}", gauss_policy(float(s), a.seed), a.episodes)
                 for s in a.sigmas.split(",")]
        rows.append(("apf", apf_policy, min(a.episodes, 2000)))
        for label, policy, n in rows:
            t0 = time.perf_counter()
            r = evaluate(mission, policy, n, a.seed, shield=False)
            k = round(r.success_rate * n)
            lo, hi = r.success_ci95
            print(f"{name:8} {label:11} {k:>7d} / {n:<6d} {r.success_rate:>9.5f} "
                  f"({lo:.5f}–{hi:.5f}) {r.collision_rate:>9.3f} {r.out_of_bounds_rate:>6.3f} "
                  f"{r.timeout_rate:>7.3f} {time.perf_counter() - t0:>6.1f}", flush=True)


if __name__ == "__main__":
    main()
