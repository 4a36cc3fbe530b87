"""Lateral guidance as a fixed-wing autopilot flies a guided course/speed setpoint.

:func:`guide` is the seam between an autopilot's navigation and any airframe (the
kinematic one in ``airframe.py``, a 6-DOF one): it turns a setpoint (course, airspeed,
altitude) and the vehicle's track into the demands an inner loop flies —
``(bank_demand_rad, airspeed_demand, altitude_demand)``. The law is chosen per call:

``LAW_TRACK`` — course tracking, as ArduPlane navigates (loiter, waypoints, position
targets; ``AP_L1_Control``): the course error η (commanded course against the ground
velocity, capped at ±90°) gives the lateral acceleration

    a = 2·V²/L1 · sin η,   L1 = NAVL1_PERIOD · NAVL1_DAMPING · V / π,

i.e. ``a = K·V·sin η`` with ``K = 2π / (period·damping)``; bank demand ``atan(a/g)``.
PX4 (offboard velocity setpoint → course and airspeed) uses the same law with NPFG's
proportional gain ``K = 4π·damping/period`` (``NPFG_PERIOD``, ``NPFG_DAMPING``); the
profile only changes the row (``realism_params.pack_ranges``).

``LAW_HOLD`` — a held guided heading, as ArduPlane flies ``MAV_CMD_GUIDED_CHANGE_HEADING``
(``ModeGuided::update``): bank demand = ``GUIDED_P`` × the heading error (course over
ground, or the nose's heading — whichever ``course`` the caller passes), limited to
``atan(accel_limit / g)`` where ``accel_limit`` is the command's param3 (ArduPlane floors
it at 0.05 m/s²).

Either way the bank demand is limited to ``LIM_ROLL_CD``; the speed setpoint is an airspeed
demand clipped to ``ARSPD_FBW_MIN``/``MAX``; the altitude is held.

Conventions: course and heading ψ are env angles (rad, 0 = east, counter-clockwise);
bank is aviation's (rad, positive right wing down, i.e. a clockwise turn). Speeds in u/s,
accelerations in u/s².
"""

from __future__ import annotations

import math

import numpy as np

from uavbridge.mission import Mission
from uavbridge.sim.jit import jit
from uavbridge.sim.realism_params import (
    Q_BANK_MAX, Q_G, Q_HDG_P, Q_NAV_K, Q_VMAX, Q_VMIN, lateral_accel_limit,
)
from uavbridge.sim.vehicle import wrap_angle

LAW_TRACK, LAW_HOLD, LAW_HOLD_HEADING = 0, 1, 2  # HOLD: on the course, HOLD_HEADING: the nose
_HALF_PI = 0.5 * math.pi


def guided_law(m: Mission, profile: str) -> tuple[int, float]:
    """How the bridge's setpoint is flown: ``(law, acceleration limit u/s²)``. ArduPlane a
    held course (``GUIDED_CHANGE_HEADING``, the bank limit as its acceleration), PX4 a
    velocity setpoint (course tracking)."""
    if profile == "px4":
        return LAW_TRACK, math.inf
    return LAW_HOLD, lateral_accel_limit(m) / m.world.metres_per_unit


@jit(inline="always")
def guide(course_cmd, speed_cmd, alt_cmd, course, groundspeed, q, law=LAW_TRACK,
          accel_limit=math.inf):
    """One vehicle's demands from its setpoint and track.

    ``course_cmd`` / ``course``: rad (env convention); ``speed_cmd``, ``groundspeed``: u/s;
    ``alt_cmd``: m; ``q``: the vehicle's realism row; ``law``: ``LAW_TRACK`` or a hold
    (the caller passes the ground course or the heading as ``course``); ``accel_limit``
    (u/s², holds only). Returns
    ``(bank_demand_rad, airspeed_demand, altitude_demand)``.
    """
    return guide_capped(course_cmd, speed_cmd, alt_cmd, course, groundspeed, q, law,
                        bank_cap(q, law, accel_limit))


@jit(inline="always")
def bank_cap(q, law, accel_limit):
    """The bank demand's limit (rad): ``LIM_ROLL_CD``, and for a hold the command's
    acceleration limit as a bank, ``atan(accel_limit / g)``."""
    if law != LAW_TRACK:
        return min(q[Q_BANK_MAX], math.atan(accel_limit / q[Q_G]))
    return q[Q_BANK_MAX]


@jit(inline="always")
def guide_capped(course_cmd, speed_cmd, alt_cmd, course, groundspeed, q, law, bmax):
    """:func:`guide` with its :func:`bank_cap` given (a loop of one row and law computes
    it once)."""
    err = wrap_angle(course_cmd - course)
    if law != LAW_TRACK:
        bank = -q[Q_HDG_P] * err  # error > 0: turn counter-clockwise = left = negative bank
    else:
        eta = min(max(err, -_HALF_PI), _HALF_PI)
        # a vehicle crawling into a headwind still turns: no less than the stall speed
        v = max(groundspeed, q[Q_VMIN])
        bank = -math.atan(q[Q_NAV_K] * v * math.sin(eta) / q[Q_G])
    bank = min(max(bank, -bmax), bmax)
    vd = min(max(speed_cmd, q[Q_VMIN]), q[Q_VMAX])
    return bank, vd, alt_cmd


@jit
def guide_batch(setpoints, course, groundspeed, Q, law, accel_limit, out):
    """``setpoints[N, 3]`` (course, speed, altitude), ``course[N]``, ``groundspeed[N]``,
    ``Q[N, Q_DIM]``, ``law[N]``, ``accel_limit[N]`` → ``out[N, 3]`` (bank, airspeed,
    altitude demands)."""
    for i in range(setpoints.shape[0]):
        out[i, 0], out[i, 1], out[i, 2] = guide(setpoints[i, 0], setpoints[i, 1], setpoints[i, 2],
                                                course[i], groundspeed[i], Q[i], law[i],
                                                accel_limit[i])


def new_demands(n: int) -> np.ndarray:
    return np.zeros((n, 3))
