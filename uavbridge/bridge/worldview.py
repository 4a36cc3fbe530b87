"""One world rebuilt from telemetry, run through the env's own compiled code.

The arrays are the env's own (``sim/kernels.alloc`` for one env, viewed at env 0) and go
through ``kernels._geometry`` / ``kernels._observe`` — the very calls of the env step — so a
world equal to the env's gives an observation and force equal to the env's, bit for bit.
"""

from __future__ import annotations

import numpy as np

from uavbridge.mission import Mission
from uavbridge.sim import kernels
from uavbridge.sim.obs_lead import lead_observation
from uavbridge.sim.params import P_L, P_UAV_VMAX, pack
from uavbridge.sim.shield import KN_DIM, ideal_model, realistic_model, shield_batch
from uavbridge.sim.world import formation_holds, hazards


class WorldView:
    def __init__(self, mission: Mission) -> None:
        self.mission = mission
        self.pk = pk = pack(mission)
        N, T, M = pk.n_uavs, pk.n_targets, pk.n_obstacles
        self.N, self.T, self.M = N, T, M
        self._st, self._sc, (self._out, _) = kernels.alloc(1, N, T, M)
        st, sc = self._st, self._sc
        st.uav_ok[:] = False
        st.tgt_ok[:] = False
        self.uav, self.uav_ok, self.tgt, self.tgt_ok = st.uav[0], st.uav_ok, st.tgt[0], st.tgt_ok
        self.obst, self.obst_ok = st.obst[0], st.obst_ok[0]
        self.d_uu, self.g_uo = sc.d_uu[0], sc.g_uo[0]
        self.collided, self.outside = sc.collided[0], sc.outside[0]
        self.obs, self.force = self._out.obs[0], self._out.force[0]
        self.kin = np.zeros((N, KN_DIM))
        self.sq, self.sk = ideal_model()
        self.lead = (0.0, 0.0)
        o = self._out
        self.shield_active, self.shield_dpsi, self.shield_dv = (
            o.shield_active[0], o.shield_dpsi[0], o.shield_dv[0])

    def set_vehicle_model(self, profile: str | None) -> None:
        """What the shield predicts: the realistic vehicle of an ArduPilot / PX4 ``profile``
        (it reads :attr:`kin`, ``Fleet.fill_kin``), or the env's ideal step (``None``)."""
        self.sq, self.sk = ideal_model() if profile is None else realistic_model(self.mission, profile)

    def set_lead(self, lead: tuple[float, float]) -> None:
        """(own, target) seconds :meth:`observe` leads the observation by (``sim/obs_lead.py``;
        the env's ``world_lead`` of the same world)."""
        self.lead = (float(lead[0]), float(lead[1]))

    def new_episode(self) -> None:
        """Forget the field's last allocation (its hysteresis), as the env does at a reset."""
        self._sc.assign[0, :] = -1

    def set_obstacles(self, circles: list[tuple[float, float, float]]) -> None:
        self.obst[:] = 0.0
        self.obst_ok[:] = False
        for m, (x, y, r) in enumerate(circles[: self.M]):
            self.obst[m] = (x, y, r)
            self.obst_ok[m] = True

    def geometry(self) -> None:
        kernels._geometry(0, self.pk.P, self._st, self._sc)

    def check(self) -> tuple[bool, bool, bool]:
        """After :meth:`geometry`: (formation holds, any collision, any out of bounds)."""
        sc = self._sc
        hazards(self.uav, self.uav_ok, self.obst_ok, self.pk.P, self.d_uu, self.g_uo,
                self.collided, self.outside)
        holds = formation_holds(self.uav, self.uav_ok, self.tgt, self.tgt_ok, self.pk.P,
                                sc.d_ut[0], sc.near[0], sc.fill[0], sc.bear[0])
        return bool(holds), bool(self.collided.any()), bool(self.outside.any())

    def judge(self, truth: tuple[np.ndarray, np.ndarray] | None = None
              ) -> tuple[bool, bool, bool, float, float]:
        """The step's outcome test — (formation holds, any collision, any out of bounds,
        min separation, min obstacle gap) — on the telemetry's world (after
        :meth:`geometry`), or on ``truth`` (vehicles, targets: true states, as the env judges)
        with the telemetry's geometry current again afterwards, as the env observes."""
        if truth is None:
            return (*self.check(), *self.min_separation())
        keep_u, keep_t = self.uav.copy(), self.tgt.copy()
        try:
            ok, tok = self.uav_ok, self.tgt_ok
            self.uav[ok], self.tgt[tok] = truth[0][ok], truth[1][tok]
            self.geometry()
            return (*self.check(), *self.min_separation())
        finally:
            self.uav[:], self.tgt[:] = keep_u, keep_t
            self.geometry()

    def observe(self, hold: int) -> np.ndarray:
        """After :meth:`geometry`: the observation ``[N, OBS_DIM]`` (led by :attr:`lead`
        along the ground velocity in :attr:`kin`, which ``Fleet.fill_kin`` fills first) and
        ``self.force``."""
        self._st.hold[0] = hold
        kernels._observe(0, self.pk.P, self._st, self._sc, self._out.obs, self._out.force)
        # a lost vehicle's row stays empty
        lead_observation(self.obs, float(self.pk.P[P_L]), float(self.pk.P[P_UAV_VMAX]),
                         *self.lead, rows=self.uav_ok.reshape(-1), vel=self.kin)
        return self.obs

    def shield(self, cmd: np.ndarray, age: np.ndarray) -> np.ndarray:
        """The env's safety shield on this world: filter ``cmd[N, 2]`` (heading rad, speed
        u/s) in place, each UAV's state ``age[N]`` s old; → ``shield_active[N]``
        (``shield_dpsi`` / ``shield_dv`` hold how much)."""
        shield_batch(self.uav, self.kin, self.uav_ok, np.maximum(age, 0.0), self.obst,
                     self.obst_ok, self.pk.P, self.pk.uav_lim, self.sq, self.sk, cmd,
                     self.shield_active, self.shield_dpsi, self.shield_dv)
        return self.shield_active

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
