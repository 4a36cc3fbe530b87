"""The mission blocks of the realistic vehicle: airframe response, wind, sensors.

Each block is optional. An absent block means the values below — ArduPlane's / ArduPilot
SITL's parameters, and for what varies in the real world (wind, gusts, roll time constant,
GPS latency and noise, setpoint delay) the range each episode draws from, so a policy
trains for the spread it will meet — and leaves the mission's hashes unchanged, so missions and checkpoints
that predate these blocks keep loading. Unlike the rest of the mission these blocks are in
SI units (metres, m/s, seconds, degrees), the units autopilot parameters use; the packing
(``sim/realism_params.py``) converts them to env units once.

A field typed :func:`~uavbridge.mission_types.spread` takes one number or ``[min, max]``:
each episode draws its value uniformly from the range (from the episode's seed).
"""

from __future__ import annotations

from typing import Annotated

from pydantic import ConfigDict, Field

from uavbridge.mission_types import _Float, spread


class _Block(_Float):
    # defaults are written as numbers / lists: validate them into Ranges like file input
    model_config = ConfigDict(extra="forbid", strict=False, frozen=True, validate_default=True)


class Response(_Block):
    """``uav.response``: how the airframe answers guidance (``sim/guidance.py``,
    ``sim/airframe.py``). Bank limit, speed range, acceleration and climb limits come from
    the ``uav:`` block itself (``max_bank_deg`` 0 means ArduPlane's 45°)."""

    roll_tau: spread(0.0, 5.0, lo_open=True) = [0.3, 0.8]
    """s, ArduPlane ``RLL2SRV_TCONST`` (its default 0.5): bank follows its demand with this
    time constant."""
    roll_rate_max_deg: Annotated[float, Field(ge=0, le=720)] = 0.0
    """deg/s, ArduPlane ``RLL2SRV_RMAX``; 0 = no limit (ArduPlane's default)."""
    airspeed_tau: Annotated[float, Field(gt=0, le=60)] = 5.0
    """s, ArduPlane ``TECS_TIME_CONST``: airspeed follows its demand (within ``max_accel``)."""
    altitude_tau: Annotated[float, Field(gt=0, le=60)] = 1.0
    """s: the height closes on its target first-order with this, the climb rate capped at
    ``max_climb_rate`` (``TECS_CLMB_MAX``) — TECS climbs at its limit, then tracks its
    rate-limited height demand within about a second."""
    l1_period: Annotated[float, Field(ge=1, le=60)] = 17.0
    """s, ArduPlane ``NAVL1_PERIOD``."""
    l1_damping: Annotated[float, Field(ge=0.6, le=1.0)] = 0.75
    """ArduPlane ``NAVL1_DAMPING``."""
    guided_p: Annotated[float, Field(gt=0, le=100_000)] = 5000.0
    """ArduPlane ``GUIDED_P``, centidegrees of bank per radian of error: a held guided
    heading (``MAV_CMD_GUIDED_CHANGE_HEADING``) is flown by this P controller, not by L1."""
    px4_roll_tau: spread(0.0, 5.0, lo_open=True) = [0.3, 0.8]
    """s, PX4 ``FW_R_TC`` (its default 0.4): the PX4 profile's bank time constant."""
    npfg_period: Annotated[float, Field(ge=1, le=60)] = 10.0
    """s, PX4 ``NPFG_PERIOD``."""
    npfg_damping: Annotated[float, Field(ge=0.1, le=1.0)] = 0.7
    """PX4 ``NPFG_DAMPING``."""


class Wind(_Block):
    """``world.wind``: mean wind plus Dryden gusts (``sim/wind.py``), drawn per episode."""

    speed: spread(0.0, 40.0) = [0.0, 7.0]
    """m/s, the mean wind (ArduPilot ``SIM_WIND_SPD``)."""
    direction_deg: spread(0.0, 360.0) = [0.0, 360.0]
    """deg, meteorological: where the wind blows FROM, clockwise from north (270 = a west
    wind, blowing toward the east); ArduPilot ``SIM_WIND_DIR``."""
    gusts: spread(0.0, 10.0) = [1.2, 2.4]
    """m/s, the Dryden horizontal gust intensity σ_u = σ_v (ArduPilot ``SIM_WIND_TURB``).
    MIL-F-8785C at 60 m: light turbulence ≈ 1.2, moderate ≈ 2.4."""


class Sensors(_Block):
    """``sensors``: what the autopilot senses (``sim/sensors.py``); telemetry is built from it."""

    gps_rate_hz: Annotated[float, Field(ge=1, le=50)] = 5.0
    """GPS fixes per second (ArduPilot ``SIM_GPS_HZ``)."""
    gps_lag_ms: spread(0.0, 1000.0) = [100.0, 250.0]
    """A fix reports the position of this long ago (``SIM_GPS_LAG_MS``)."""
    gps_noise_m: spread(0.0, 50.0) = [0.0, 2.0]
    """σ of the horizontal position noise per axis, metres (``SIM_GPS_NOISE``)."""
    gps_vel_noise: Annotated[float, Field(ge=0, le=10)] = 0.0
    """σ of the GPS ground-velocity noise per axis, m/s."""
    alt_noise_m: Annotated[float, Field(ge=0, le=50)] = 0.0
    """σ of the barometric altitude noise, metres (``SIM_BARO_RND``)."""
    heading_noise_deg: Annotated[float, Field(ge=0, le=45)] = 0.0
    """σ of the heading noise (compass / AHRS yaw)."""
    attitude_noise_deg: Annotated[float, Field(ge=0, le=45)] = 0.0
    """σ of the roll noise (AHRS)."""
    setpoint_delay_ms: spread(0.0, 1000.0) = [0.0, 250.0]
    """Link and autopilot delay: a decision's setpoint reaches the vehicle this long after the
    decision instant (the previous one is flown until then). The env and the realistic SITL
    (``SIM_SP_DELAY_MS``) model it; over MAVLink the bridge's own latency adds to it."""
    decision_jitter_ms: Annotated[float, Field(ge=0, le=500)] = 50.0
    """Each decision's setpoint arrives a further uniform 0…this late (the decision loop's
    timing jitter; the SITL's ``SIM_SP_JITTER_MS``), like ``setpoint_delay_ms``."""
