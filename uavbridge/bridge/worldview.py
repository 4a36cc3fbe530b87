"""One world rebuilt from telemetry, run through the env's own compiled code.

The arrays have the env's shapes (``sim/kernels.alloc`` for one env) and are passed to
``sim/world.geometry``, ``build_obs``, ``hazards``, ``formation_holds`` and
``sim/apf.apf_force`` exactly as ``kernels._geometry/_observe/_step_env`` do, so a world
equal to the env's gives an observation equal to the env's, bit for bit.
"""

from __future__ import annotations

import numpy as np

from uavbridge.mission import Mission
from uavbridge.sim.apf import apf_force
from uavbridge.sim.obs_spec import OBS_DIM
from uavbridge.sim.params import pack
from uavbridge.sim.vehicle import STATE_DIM
from uavbridge.sim.world import build_obs, formation_holds, geometry, hazards


class WorldView:
    def __init__(self, mission: Mission) -> None:
        self.mission = mission
        self.pk = pk = pack(mission)
        N, T, M = pk.n_uavs, pk.n_targets, pk.n_obstacles
        self.N, self.T, self.M = N, T, M
        f, i, b = np.float64, np.int64, np.bool_
        self.uav = np.zeros((N, STATE_DIM))
        self.uav_ok = np.zeros(N, b)
        self.tgt = np.zeros((T, STATE_DIM))
        self.tgt_ok = np.zeros(T, b)
        self.obst = np.zeros((M, 3))
        self.obst_ok = np.zeros(M, b)
        self.d_ut = np.zeros((N, T))
        self.d_uu = np.zeros((N, N))
        self.g_uo = np.zeros((N, M))
        self.near = np.zeros(N, i)
        self.fill = np.zeros(T, i)
        self.kin = np.zeros((N, 4))
        self.tv = np.zeros((T, 2))
        self.idx = np.zeros(8, i)
        self.dist = np.zeros(8)
        self.assign = np.zeros(N, i)
        self.bear = np.zeros(N, f)
        self.rank = np.zeros(N, i)
        self.count = np.zeros(T, i)
        self.collided = np.zeros(N, b)
        self.outside = np.zeros(N, b)
        self.obs = np.zeros((N, OBS_DIM), np.float32)
        self.force = np.zeros((N, 2), np.float32)

    def set_obstacles(self, circles: list[tuple[float, float, float]]) -> None:
        self.obst[:] = 0.0
        self.obst_ok[:] = False
        for m, (x, y, r) in enumerate(circles[: self.M]):
            self.obst[m] = (x, y, r)
            self.obst_ok[m] = True

    def geometry(self) -> None:
        geometry(self.uav, self.uav_ok, self.tgt, self.tgt_ok, self.obst, self.obst_ok,
                 self.pk.P, self.d_ut, self.d_uu, self.g_uo, self.near, self.fill, self.kin,
                 self.tv)

    def check(self) -> tuple[bool, bool, bool]:
        """After :meth:`geometry`: (formation holds, any collision, any out of bounds)."""
        hazards(self.uav, self.uav_ok, self.obst_ok, self.pk.P, self.d_uu, self.g_uo,
                self.collided, self.outside)
        holds = formation_holds(self.uav, self.uav_ok, self.tgt, self.tgt_ok, self.pk.P,
                                self.d_ut, self.near, self.fill, self.bear)
        return bool(holds), bool(self.collided.any()), bool(self.outside.any())

    def observe(self, hold: int) -> np.ndarray:
        """After :meth:`geometry`: the observation ``[N, OBS_DIM]`` and ``self.force``."""
        build_obs(self.uav, self.uav_ok, self.tgt, self.tgt_ok, self.obst, self.obst_ok, hold,
                  self.pk.P, self.d_ut, self.d_uu, self.g_uo, self.fill, self.kin, self.tv,
                  self.idx, self.dist, self.obs)
        apf_force(self.uav, self.uav_ok, self.tgt, self.tgt_ok, self.obst, self.obst_ok,
                  self.pk.P, self.d_ut, self.d_uu, self.g_uo, self.kin, self.tv, self.assign,
                  self.bear, self.rank, self.count, self.force)
        return self.obs

    def min_separation(self) -> tuple[float, float]:
        """(min UAV–UAV centre distance, min UAV–obstacle surface gap) of present ones, units."""
        ok = np.flatnonzero(self.uav_ok)
        d = np.inf
        if len(ok) > 1:
            sub = self.d_uu[np.ix_(ok, ok)] + np.eye(len(ok)) * 1e18
            d = float(sub.min())
        g = np.inf
        if len(ok) and self.obst_ok.any():
            g = float(self.g_uo[np.ix_(ok, np.flatnonzero(self.obst_ok))].min())
        return d, g
