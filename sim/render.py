"""Draw one episode to PNG (``sim --png``) on the map of ``sim/draw.py``: obstacles, target
paths and rings, UAV tracks with time marks, in metres with a scale bar and a legend."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from uavbridge.sim.draw import Scene, Track, draw_scene
from uavbridge.sim.rollout import Trajectory

from uavbridge.mission import Mission


def draw_episode(mission: Mission, traj: Trajectory, path: str | Path, title: str = "") -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    b = mission.world.bounds
    uav, tgt = np.stack(traj.uav), np.stack(traj.tgt)  # [steps, N, 2], [steps, T, 2]
    t = np.arange(len(uav)) * mission.world.dt
    scene = Scene(bounds=(b.x.min, b.x.max, b.y.min, b.y.max),
                  metres_per_unit=mission.world.metres_per_unit,
                  uavs=[Track(uav[:, i], t) for i in range(uav.shape[1])],
                  targets=[Track(tgt[:, j], t) for j in range(tgt.shape[1])],
                  obstacles=[tuple(o[:3]) for o in (traj.obstacles if traj.obstacles is not None
                                                    else [])],
                  ring=(mission.task.ring.inner, mission.task.ring.outer),
                  uav_radius=mission.uav.radius)
    fig, ax = plt.subplots(figsize=(8.2, 6.4), dpi=110)
    fig.subplots_adjust(left=0.1, right=0.76)  # the legend sits right of the map
    draw_scene(ax, scene)
    status = "success" if traj.success else "no success"
    ax.set_title(title or f"{mission.name}: {len(uav) - 1} steps, {status}", fontsize=9)
    try:
        fig.savefig(path)
    finally:
        plt.close(fig)
