"""The apf expert over a grid of ``apf:`` settings: how the field's parameters were chosen.

    .venv/bin/python tools/apf_grid.py --mission s5 --seed 8 \
        --grid '{"repulsion": [0.002, 0.012], "d0_uav": [0.15, 0.25]}'

Each cell flies one batch of episodes (env seed 8 by default: the validation set, neither
training's nor the held-out seed 7) with the mission's ``apf:`` block updated by the cell,
and prints success rate and step cost. A diagnostic, not a test.
"""

from __future__ import annotations

import argparse
import itertools
import json

import numpy as np

from uavbridge.mission import load_mission
from uavbridge.seeds import VALIDATION_SEED
from uavbridge.sim.env import UavEnv
from uavbridge.sim.rollout import apf_policy


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mission", default="s5")
    ap.add_argument("--episodes", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=VALIDATION_SEED)
    ap.add_argument("--grid", default="{}", help='JSON: {"apf field": [values, ...], ...}')
    a = ap.parse_args()
    base = load_mission(a.mission)
    grid: dict = json.loads(a.grid)
    for vals in itertools.product(*grid.values()):
        cell = dict(zip(grid, vals))
        m = base.model_copy(update={"apf": base.apf.model_copy(update=cell)})
        env = UavEnv(m, num_envs=a.episodes, seed=a.seed, with_force=True)
        obs, alive = env.obs, np.ones(a.episodes, bool)  # episode 0 of each env
        success, length = np.zeros(a.episodes, bool), np.zeros(a.episodes, int)
        for t in range(m.world.max_steps):
            obs, _, done, info = env.step(apf_policy(obs, env))
            end = done & alive
            success[end], length[end] = info["success"][end], t + 1
            alive &= ~done
            if not alive.any():
                break
        cost = length[success].mean() if success.any() else float("nan")
        print(f"{a.mission} seed {a.seed} {cell or '(as in the YAML)'}: success "
              f"{success.mean():.3f}, step cost {cost:.1f}", flush=True)


if __name__ == "__main__":
    main()
