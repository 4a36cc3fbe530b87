"""``--model jsbsim``: the realistic vehicle with the JSBSim 6-DOF airframe
(``sim/jsbsim_airframe.py``) in place of the kinematic one.

Wind (mean + Dryden gusts), guidance and sensors stay those of ``sim/fleet.py``
(:func:`~uavbridge.sim.fleet.fleet_guide`, ``sensors.sense_batch``): each SITL tick the
guidance demands and the wind each vehicle feels go to JSBSim, which runs its inner loops
at twice the tick rate (100 Hz at the default 50 Hz tick), and its state comes back into
the fleet's rows. A vehicle whose FDM diverges or hits the ground is reported once in
:attr:`new_crashes`; the others fly on.
"""

from __future__ import annotations

import numpy as np

from uavbridge.sim.airframe import A_PHI, A_VGX, A_VGY, A_VZ
from uavbridge.sim.fleet import RealisticFleet, fleet_guide
from uavbridge.sim.sensors import sense_batch
from uavbridge.sim.vehicle import S_ALT, S_PSI, S_V, S_W, S_X, S_Y
from uavbridge.sim.wind import WS_E, WS_N

SUBSTEPS = 2  # JSBSim steps per SITL tick


class JsbsimModel:
    def __init__(self, fleet: RealisticFleet, geo, tick_dt: float) -> None:
        from uavbridge.sim.jsbsim_airframe import JsbsimFleet  # jsbsim is an optional extra
        self.fleet, self.mpu = fleet, geo.mpu
        self.jsb = JsbsimFleet(fleet.n, dt=tick_dt / SUBSTEPS, geo=geo)
        self._reported = np.zeros(fleet.n, np.bool_)
        self.new_crashes: list[int] = []

    def reset(self) -> None:
        """Place every JSBSim vehicle where the fleet's rows are: airborne at its heading
        and airspeed, or at rest on the ground (altitude below 1 m) for a takeoff."""
        from uavbridge.sim.jsbsim_airframe import Pose
        st, mpu = self.fleet.state, self.mpu
        for i in range(self.fleet.n):
            alt = float(st[i, S_ALT])
            self.jsb.reset(i, Pose(x=float(st[i, S_X]) * mpu, y=float(st[i, S_Y]) * mpu,
                                   alt=alt, psi=float(st[i, S_PSI]),
                                   airspeed=float(st[i, S_V]) * mpu, on_ground=alt < 1.0))
        self._reported[:] = self.jsb.crashed
        self._copy_back(np.ones(self.fleet.n, np.bool_))

    def step(self, sp: np.ndarray, flying: np.ndarray) -> None:
        f, mpu = self.fleet, self.mpu
        f.tick += 1
        f.mask[:] = flying & ~self.jsb.crashed
        fleet_guide(f.state, sp, f.law, f.accel, f.mask, f.Q, f.wind, f.keys, f.demands, f.tick)
        dem = f.demands.copy()
        dem[:, 1] *= mpu  # airspeed demand, m/s
        wind = np.zeros((f.n, 3))
        wind[:, 0], wind[:, 1] = f.wind[:, WS_N] * mpu, f.wind[:, WS_E] * mpu
        self.jsb.step(dem, wind, n_steps=SUBSTEPS, mask=f.mask)
        self._copy_back(f.mask)
        sense_batch(f.hist, f.sensed, f.state, f.Q, f.keys[:, 1], f.tick)
        fresh = self.jsb.crashed & ~self._reported
        self._reported |= fresh
        self.new_crashes = np.flatnonzero(fresh).tolist()

    def _copy_back(self, rows: np.ndarray) -> None:
        """JSBSim's state (metres, m/s) into the fleet's rows (env units) for ``rows``."""
        s, st, mpu = self.jsb.state(), self.fleet.state, self.mpu
        for col, v in ((S_X, s["x"] / mpu), (S_Y, s["y"] / mpu), (S_ALT, s["alt"]),
                       (S_PSI, s["psi"]), (S_V, s["vt"] / mpu), (S_W, s["psi_dot"]),
                       (A_PHI, s["phi"]), (A_VGX, s["ve"] / mpu), (A_VGY, s["vn"] / mpu),
                       (A_VZ, -s["vd"])):
            st[rows, col] = v[rows]
