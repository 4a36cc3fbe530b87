"""``eval --png``: the first episodes of the episode set, each in its own panel with its
outcome, on the map of ``sim/draw.py``.

Episode ``i < k`` of ``evaluate(mission, policy, episodes, seed)`` is env ``i``'s first
episode (``rollout.episode_slot``), so running ``k`` envs with the same seed replays
exactly those worlds; the panels show what the policy did in them here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from uavbridge.mission import Mission
from uavbridge.sim.draw import OUTCOME_COLOURS, Scene, Track, draw_scene
from uavbridge.sim.env import UavEnv
from uavbridge.sim.rollout import Policy
from uavbridge.sim.vehicle import S_X, S_Y

OUTCOMES = ("success", "collision", "out_of_bounds", "truncated")


@dataclass
class Sample:
    scene: Scene
    outcome: str        # success, collision, out_of_bounds or timeout
    steps: int


def sample_episodes(mission: Mission, policy: Policy, seed: int, k: int,
                    **world) -> list[Sample]:
    """Fly the first ``k`` episodes of the set of ``seed`` and keep their tracks; ``world``:
    the env's ``fidelity`` / ``nominal`` / ``shield``."""
    env = UavEnv(mission, num_envs=k, seed=seed,
                 with_force=bool(getattr(policy, "needs_force", False)), **world)
    dt = mission.world.dt
    uav, tgt = [env.uav[:, :, [S_X, S_Y]].copy()], [env.tgt[:, :, [S_X, S_Y]].copy()]
    obst = [env.obst[e][env.obst_ok[e]][:, :3].copy() for e in range(k)]
    end = np.full(k, -1)
    outcome = [""] * k
    obs = env.obs
    while (end < 0).any():
        obs, _, done, info = env.step(policy(obs, env))
        # a world that ended has reset already: its last recorded positions stand for the end
        uav.append(np.where((done | (end >= 0))[:, None, None], uav[-1], env.uav[:, :, [S_X, S_Y]]))
        tgt.append(np.where((done | (end >= 0))[:, None, None], tgt[-1], env.tgt[:, :, [S_X, S_Y]]))
        for e in np.flatnonzero(done & (end < 0)):
            end[e] = info["steps"][e]
            kind = next(o for o in OUTCOMES if info[o][e])
            outcome[e] = "timeout" if kind == "truncated" else kind
    U, T = np.stack(uav), np.stack(tgt)     # [steps + 1, E, N|T, 2]
    b = mission.world.bounds
    out = []
    for e in range(k):
        n = int(end[e]) + 1
        t = np.arange(n) * dt
        out.append(Sample(Scene(bounds=(b.x.min, b.x.max, b.y.min, b.y.max),
                                metres_per_unit=mission.world.metres_per_unit,
                                uavs=[Track(U[:n, e, i], t) for i in range(U.shape[2])],
                                targets=[Track(T[:n, e, j], t) for j in range(T.shape[2])],
                                obstacles=[tuple(o) for o in obst[e]],
                                ring=(mission.task.ring.inner, mission.task.ring.outer),
                                uav_radius=mission.uav.radius),
                          outcome[e], int(end[e])))
    return out


def draw_grid(samples: list[Sample], path: str | Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    k = len(samples)
    cols = math.ceil(math.sqrt(k))
    rows = math.ceil(k / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(2.6 * cols + 1.6, 2.6 * rows + 0.5), dpi=110,
                             squeeze=False)
    for i, ax in enumerate(axes.flat):
        if i >= k:
            ax.axis("off")
            continue
        s = samples[i]
        draw_scene(ax, s.scene, legend=i == cols - 1, compact=True)
        ax.set_title(f"episode {i} · {s.outcome.replace('_', ' ')} · {s.steps} steps",
                     fontsize=7, color=OUTCOME_COLOURS.get(s.outcome, "k"))
        for sp in ax.spines.values():
            sp.set_edgecolor(OUTCOME_COLOURS.get(s.outcome, "k"))
            sp.set_linewidth(1.5)
    wins = sum(s.outcome == "success" for s in samples)
    fig.suptitle(f"{title} · {wins}/{k} shown succeed", fontsize=9)
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    try:
        fig.savefig(path)
    finally:
        plt.close(fig)
