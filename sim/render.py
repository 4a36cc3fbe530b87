"""Draw one episode to PNG: obstacles, target paths, UAV tracks and the final formation."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from uavbridge.sim.rollout import Trajectory

from uavbridge.mission import Mission


def draw_episode(mission: Mission, traj: Trajectory, path: str | Path, title: str = "") -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle, Rectangle

    b = mission.world.bounds
    fig, ax = plt.subplots(figsize=(6.4, 6.4), dpi=110)
    ax.add_patch(Rectangle((b.x.min, b.y.min), b.x.max - b.x.min, b.y.max - b.y.min,
                           fill=False, lw=1.5, ec="black"))
    for x, y, r in traj.obstacles if traj.obstacles is not None else []:
        ax.add_patch(Circle((x, y), r, color="0.45", alpha=0.8))
    uav = np.stack(traj.uav)  # [steps, N, 2]
    tgt = np.stack(traj.tgt)
    colors = plt.get_cmap("tab10")
    for i in range(uav.shape[1]):
        ax.plot(uav[:, i, 0], uav[:, i, 1], lw=1.2, color=colors(i % 10))
        ax.plot(*uav[-1, i], marker="^", ms=7, color=colors(i % 10))
        ax.plot(*uav[0, i], marker="o", ms=4, color=colors(i % 10), alpha=0.6)
    ring = mission.task.ring
    for j in range(tgt.shape[1]):
        ax.plot(tgt[:, j, 0], tgt[:, j, 1], "--", lw=1.5, color="crimson")
        ax.plot(*tgt[-1, j], marker="*", ms=14, color="crimson")
        for r in (ring.inner, ring.outer):
            if r > 0:
                ax.add_patch(Circle(tuple(tgt[-1, j]), r, fill=False, ls=":", ec="crimson"))
    ax.set_xlim(b.x.min - 0.05, b.x.max + 0.05)
    ax.set_ylim(b.y.min - 0.05, b.y.max + 0.05)
    ax.set_aspect("equal")
    status = "success" if traj.success else "no success"
    ax.set_title(title or f"{mission.name}: {len(uav) - 1} steps, {status}")
    ax.set_xlabel("x (env units, east)")
    ax.set_ylabel("y (env units, north)")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
