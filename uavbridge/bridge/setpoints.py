"""Setpoints on the wire, per autopilot profile.

ArduPilot (ArduPlane GUIDED): MAV_CMD_GUIDED_CHANGE_HEADING (43002, param1 0 = course over
ground, param2 compass degrees) and MAV_CMD_GUIDED_CHANGE_SPEED (43000, param1 0 =
airspeed, param2 m/s), as COMMAND_LONG.
PX4 (OFFBOARD): SET_POSITION_TARGET_LOCAL_NED, frame LOCAL_NED, velocity only
(vx north, vy east, vz 0) — the commanded heading and speed as a velocity vector.
"""

from __future__ import annotations

import math
import time

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mav

from uavbridge.mavlink.geo import psi_to_yaw_deg

CMD_GUIDED_SPEED, CMD_GUIDED_HEADING = mav.MAV_CMD_GUIDED_CHANGE_SPEED, mav.MAV_CMD_GUIDED_CHANGE_HEADING
# ignore position (bits 0-2), acceleration (6-8), yaw (10), yaw rate (11)
VEL_MASK = 0b110111000111


class ArduPilotSetpoints:
    name = "ardupilot"

    def __init__(self, link, mpu: float) -> None:
        self.link, self.mpu = link, mpu

    def send(self, i: int, psi: float, v: float, alt: float) -> None:
        self.link.command(i, CMD_GUIDED_HEADING, 0, psi_to_yaw_deg(psi), 0)
        self.link.command(i, CMD_GUIDED_SPEED, 0, v * self.mpu, 0)


class Px4Setpoints:
    name = "px4"

    def __init__(self, link, mpu: float) -> None:
        self.link, self.mpu = link, mpu
        self.t_ms = 0

    def send(self, i: int, psi: float, v: float, alt: float) -> None:
        s = v * self.mpu
        vn, ve = s * math.sin(psi), s * math.cos(psi)
        self.link.send(i, mav.MAVLink_set_position_target_local_ned_message(
            self.t_ms, i + 1, 1, mav.MAV_FRAME_LOCAL_NED, VEL_MASK, 0, 0, 0, vn, ve, 0.0,
            0, 0, 0, 0, 0))


def for_profile(profile: str, link, mpu: float):
    return Px4Setpoints(link, mpu) if profile == "px4" else ArduPilotSetpoints(link, mpu)


class SetpointStream:
    """Every vehicle's current setpoint (ψ, speed, altitude), sent to all not lost; the
    control loop re-sends it between decisions."""

    def __init__(self, n: int, fleet) -> None:
        self.sp = np.zeros((n, 3))
        self.fleet = fleet  # its ``lost`` flags: no setpoints to a lost vehicle
        self.wire = None  # ArduPilotSetpoints | Px4Setpoints, once the profile is known
        self.last_send = 0.0

    def send_all(self) -> None:
        for i in range(len(self.sp)):
            if not self.fleet.lost[i]:
                self.wire.send(i, *self.sp[i])
        self.last_send = time.monotonic()
