"""The mission's world as the env draws it: targets, their motion, obstacles, spawns.

Everything comes from :func:`uavbridge.sim.kernels.reset_world` with the env's key for
env ``env``, episode ``episode`` (default 0, 0: the first episode of any ``eval --seed``
set), so the SITL flies in the exact world ``uavbridge sim`` / ``eval`` evaluates.
"""

from __future__ import annotations

import numpy as np

from uavbridge.mission import Mission
from uavbridge.sim.kernels import episode_key, move_targets, reset_world
from uavbridge.sim.params import pack
from uavbridge.sim.vehicle import STATE_DIM


class World:
    def __init__(self, mission: Mission, n_uavs: int, seed: int, env: int = 0,
                 episode: int = 0) -> None:
        self.mission = mission
        self.pk = pack(mission)
        self.key = np.uint64(episode_key(np.uint64(seed), np.uint64(env), np.uint64(episode)))
        T, M = self.pk.n_targets, self.pk.n_obstacles
        self.uav0 = np.zeros((n_uavs, STATE_DIM))
        self.tgt = np.zeros((T, STATE_DIM))
        self.wp = np.zeros((T, 2))
        self.wp_idx = np.zeros(T, dtype=np.int64)
        self.obst = np.zeros((max(M, 1), 3))[:M]
        self.obst_ok = np.zeros(M, dtype=np.bool_)
        reset_world(self.key, self.pk.P, self.pk.uav_lim, self.pk.tgt_lim, self.pk.route,
                    self.pk.fixed_obstacles, self.uav0, self.tgt, self.wp, self.wp_idx,
                    self.obst, self.obst_ok)
        self.step = 0  # env steps the targets have moved

    def obstacles(self) -> list[tuple[float, float, float]]:
        """(x, y, radius) in env units of the obstacles present in this world."""
        return [tuple(map(float, self.obst[m])) for m in range(len(self.obst)) if self.obst_ok[m]]

    def move_targets(self) -> None:
        """One env step (mission ``world.dt``) of target motion."""
        move_targets(self.key, self.step, self.pk.P, self.pk.tgt_lim, self.pk.route,
                     self.tgt, self.wp, self.wp_idx)
        self.step += 1
