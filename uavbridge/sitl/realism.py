"""The realistic vehicle's parameters as autopilot parameters: ArduPilot / PX4 names, the
units a GCS shows, and how a PARAM_SET changes the simulation of that vehicle.

Each row maps a parameter onto columns of the vehicle's realism row (``sim/realism_params``,
env units and radians); a value shown to a GCS is in the autopilot's own unit (centidegrees
for ``LIM_ROLL_CD``, m/s, ms). ArduPlane 4.5 (the version this SITL reports) calls the
airspeed limits ``AIRSPEED_MIN`` / ``AIRSPEED_MAX`` (``ARSPD_FBW_MIN`` / ``MAX`` before 4.5).
"""

from __future__ import annotations

import math

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mav

from uavbridge.sim.realism_params import (
    Q_ALT_NOISE,
    Q_BANK_MAX,
    Q_CLIMB,
    Q_GPS_EVERY,
    Q_GPS_LAG,
    Q_GPS_NOISE,
    Q_GUST_SIG,
    Q_H,
    Q_JITTER,
    Q_NAV_K,
    Q_ROLL_RMAX,
    Q_ROLL_TAU,
    Q_SP_DELAY,
    Q_V_TAU,
    Q_VMAX,
    Q_VMIN,
    Q_WIND_DIR,
    Q_WIND_SPD,
    nav_k,
)

_DEG = 180.0 / math.pi

# name → (columns, scale from the row's unit to the shown unit; "mpu": × metres_per_unit)
_COMMON = {
    "SIM_WIND_SPD": ((Q_WIND_SPD,), "mpu"),
    "SIM_WIND_DIR": ((Q_WIND_DIR,), _DEG),
    "SIM_WIND_TURB": ((Q_GUST_SIG,), "mpu"),
    "SIM_GPS_LAG_MS": ((Q_GPS_LAG,), 1000.0),
    "SIM_GPS_NOISE": ((Q_GPS_NOISE,), "mpu"),
    "SIM_BARO_RND": ((Q_ALT_NOISE,), 1.0),
    # the link's delay on a client's setpoints (sitl/link_delay.py), as the env draws it
    "SIM_SP_DELAY_MS": ((Q_SP_DELAY,), 1000.0),
    "SIM_SP_JITTER_MS": ((Q_JITTER,), 1000.0),
}
_ARDUPILOT = {
    "LIM_ROLL_CD": ((Q_BANK_MAX,), 100.0 * _DEG),
    "RLL2SRV_TCONST": ((Q_ROLL_TAU,), 1.0),
    "RLL2SRV_RMAX": ((Q_ROLL_RMAX,), _DEG),
    "AIRSPEED_MIN": ((Q_VMIN,), "mpu"),
    "AIRSPEED_MAX": ((Q_VMAX,), "mpu"),
    "TECS_TIME_CONST": ((Q_V_TAU,), 1.0),
    "TECS_CLMB_MAX": ((Q_CLIMB,), 1.0),
}
_PX4 = {
    "FW_R_LIM": ((Q_BANK_MAX,), _DEG),
    "FW_R_TC": ((Q_ROLL_TAU,), 1.0),
    "FW_R_RMAX": ((Q_ROLL_RMAX,), _DEG),
    "FW_AIRSPD_MIN": ((Q_VMIN,), "mpu"),
    "FW_AIRSPD_MAX": ((Q_VMAX,), "mpu"),
    "FW_T_CLMB_MAX": ((Q_CLIMB,), 1.0),
}
# the lateral-guidance gain comes from two parameters: (period, damping) → K
_NAV = {"ardupilot": ("NAVL1_PERIOD", "NAVL1_DAMPING"), "px4": ("NPFG_PERIOD", "NPFG_DAMPING")}
_GPS_HZ = "SIM_GPS_HZ"
_TYPES = {"LIM_ROLL_CD": mav.MAV_PARAM_TYPE_INT16, "SIM_GPS_LAG_MS": mav.MAV_PARAM_TYPE_INT16,
          "SIM_SP_DELAY_MS": mav.MAV_PARAM_TYPE_INT16, "SIM_SP_JITTER_MS": mav.MAV_PARAM_TYPE_INT16,
          _GPS_HZ: mav.MAV_PARAM_TYPE_INT8}


class RealismParams:
    """The realism parameters of one profile: their shown values for a vehicle's row and
    the write-back of a changed value."""

    def __init__(self, profile: str, mpu: float, nav: tuple[float, float]) -> None:
        self.profile, self.mpu = profile, mpu
        self.simple = dict(_COMMON, **(_PX4 if profile == "px4" else _ARDUPILOT))
        self.nav_names = _NAV[profile]
        self.nav0 = nav  # (period, damping) of the mission

    @property
    def names(self) -> list[str]:
        return [*self.simple, *self.nav_names, _GPS_HZ]

    def _scale(self, s) -> float:
        return self.mpu if s == "mpu" else s

    def shown(self, q: np.ndarray, user: dict[str, float]) -> dict[str, float]:
        """Every parameter's value as a GCS sees it, from row ``q``; the guidance period and
        damping (folded into one gain in the row) from ``user`` or the mission."""
        out = {n: float(q[cols[0]]) * self._scale(s) for n, (cols, s) in self.simple.items()}
        for name, v0 in zip(self.nav_names, self.nav0):
            out[name] = user.get(name, v0)
        out[_GPS_HZ] = round(1.0 / (q[Q_H] * q[Q_GPS_EVERY]), 3)
        return out

    @staticmethod
    def type_of(name: str) -> int:
        return _TYPES.get(name, mav.MAV_PARAM_TYPE_REAL32)

    def apply(self, q: np.ndarray, name: str, value: float, shown: dict[str, float]) -> bool:
        """Write a changed parameter into row ``q`` (then re-derive the row); ``shown``: the
        vehicle's current values (for the two-parameter gains). False: not a realism name."""
        if name in self.simple:
            cols, s = self.simple[name]
            for c in cols:
                q[c] = value / self._scale(s)
            return True
        if name in self.nav_names:
            period = value if name == self.nav_names[0] else shown[self.nav_names[0]]
            damping = value if name == self.nav_names[1] else shown[self.nav_names[1]]
            q[Q_NAV_K] = nav_k(self.profile, period, damping)
            return True
        if name == _GPS_HZ:
            q[Q_GPS_EVERY] = max(1.0, round(1.0 / (q[Q_H] * value)))
            return True
        return False
