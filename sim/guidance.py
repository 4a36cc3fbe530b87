"""Lateral guidance as a fixed-wing autopilot flies a guided course/speed setpoint.

:func:`guide` is the seam between an autopilot's navigation and any airframe (the
kinematic one in ``airframe.py``, a 6-DOF one): it turns a setpoint (course, airspeed,
altitude) and the vehicle's ground track into the demands an inner loop flies —
``(bank_demand_rad, airspeed_demand, altitude_demand)``.

ArduPlane (GUIDED, ``AP_L1_Control``): the course error η (between the commanded course
and the ground velocity, capped at ±90°) gives the lateral acceleration

    a = 2·V²/L1 · sin η,   L1 = NAVL1_PERIOD · NAVL1_DAMPING · V / π,

i.e. ``a = K·V·sin η`` with ``K = 2π / (period·damping)``; the bank demand is
``atan(a/g)`` limited to ``LIM_ROLL_CD``. PX4 (offboard velocity setpoint → course and
airspeed) uses the same law with NPFG's proportional gain ``K = 4π·damping/period``
(``NPFG_PERIOD``, ``NPFG_DAMPING``) and ``FW_R_TC`` as the roll time constant; the
profile only changes the row (``realism_params.pack_ranges``). The speed setpoint is an
airspeed demand clipped to ``ARSPD_FBW_MIN``/``MAX``; the altitude is held.

Conventions: course and heading ψ are env angles (rad, 0 = east, counter-clockwise);
bank is aviation's (rad, positive right wing down, i.e. a clockwise turn). Speeds in u/s.
"""

from __future__ import annotations

import math

import numpy as np

from uavbridge.sim.jit import jit
from uavbridge.sim.realism_params import Q_BANK_MAX, Q_G, Q_NAV_K, Q_VMAX, Q_VMIN
from uavbridge.sim.vehicle import wrap_angle

_HALF_PI = 0.5 * math.pi


@jit(inline="always")
def guide(course_cmd, speed_cmd, alt_cmd, course, groundspeed, q):
    """One vehicle's demands from its setpoint and ground track.

    ``course_cmd`` / ``course``: rad (env convention); ``speed_cmd``, ``groundspeed``: u/s;
    ``alt_cmd``: m; ``q``: the vehicle's realism row. Returns
    ``(bank_demand_rad, airspeed_demand, altitude_demand)``.
    """
    eta = min(max(wrap_angle(course_cmd - course), -_HALF_PI), _HALF_PI)
    # a vehicle crawling into a headwind still turns: no less than the stall speed
    v = max(groundspeed, q[Q_VMIN])
    a = q[Q_NAV_K] * v * math.sin(eta)
    bank = -math.atan(a / q[Q_G])  # η > 0: turn counter-clockwise = left = negative bank
    bmax = q[Q_BANK_MAX]
    bank = min(max(bank, -bmax), bmax)
    vd = min(max(speed_cmd, q[Q_VMIN]), q[Q_VMAX])
    return bank, vd, alt_cmd


@jit
def guide_batch(setpoints, course, groundspeed, Q, out):
    """``setpoints[N, 3]`` (course, speed, altitude), ``course[N]``, ``groundspeed[N]``,
    ``Q[N, Q_DIM]`` → ``out[N, 3]`` (bank, airspeed, altitude demands)."""
    for i in range(setpoints.shape[0]):
        out[i, 0], out[i, 1], out[i, 2] = guide(setpoints[i, 0], setpoints[i, 1], setpoints[i, 2],
                                                course[i], groundspeed[i], Q[i])


def new_demands(n: int) -> np.ndarray:
    return np.zeros((n, 3))
