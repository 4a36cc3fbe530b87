"""The wind triangle: the policy's ground speed as the airspeed a fixed wing is told to fly.

A policy's speed is over the ground — on the ideal step, which has no wind, the two are one.
An autopilot flies an airspeed: ArduPlane's ``MAV_CMD_GUIDED_CHANGE_SPEED`` accepts only
``SPEED_TYPE_AIRSPEED`` (a ground speed is denied), and PX4 flies an offboard velocity as a
course and an airspeed. Both hold the commanded *course* over the ground already (their
navigation crabs into the wind), so only the speed is left to the ground station: fly the
airspeed whose air vector, added to the wind, gives the demanded speed along the course,

    airspeed = | g·(cos χ, sin χ) − w |,   clipped to the airframe's airspeed range,

where the wind ``w`` is the autopilot's own estimate as it reports it (ArduPilot ``WIND``,
PX4 ``WIND_COV``; an EKF's wind settles on the mean wind, too slow for the gusts, and the
SITL and the env, ``env_vehicle.real_sense``, report the mean), or for an autopilot that
reports none, the estimate a
dead-reckoning ground station makes from telemetry, :func:`wind_estimate`. Where the
demand lies outside what the range can reach (downwind slower than airspeed_min + wind) the
clip leaves the nearest airspeed. The env (``sim/kernels.py``) and the bridge
(``bridge/control_loop.py``) solve it with :func:`airspeed_for`; the shield's model and the
bridge's fallback estimate the wind with :func:`wind_estimate`.
"""

from __future__ import annotations

import math

from uavbridge.sim.jit import jit

SPEEDS = ("ground", "air")
"""What a policy's speed means on the realistic vehicle: over the ground (solved through the
wind triangle) or the airspeed sent as it is."""


@jit(inline="always")
def wind_estimate(vx, vy, vair, psi):
    """(east, north) wind: the ground velocity ``(vx, vy)`` minus the airspeed ``vair`` along
    the nose's heading ``psi`` (env angle)."""
    return vx - vair * math.cos(psi), vy - vair * math.sin(psi)


@jit(inline="always")
def airspeed_for(course, ground_speed, we, wn, vmin, vmax):
    """The airspeed that flies ``ground_speed`` along ``course`` in the wind ``(we, wn)``,
    clipped to ``[vmin, vmax]``."""
    ax = ground_speed * math.cos(course) - we
    ay = ground_speed * math.sin(course) - wn
    return min(max(math.sqrt(ax * ax + ay * ay), vmin), vmax)
