"""Env units ↔ WGS-84 and heading conventions, for the SITL and the bridge alike.

A flat-earth tangent plane at the mission origin: exact enough over a few km (the error
at 5 km is < 2 m), and cheap enough to vectorize over all vehicles each tick.
The env's heading ψ is a math angle (0 east, CCW); MAVLink's yaw is a compass angle
(0 north, CW).
"""

from __future__ import annotations

import math

R_EARTH = 6378137.0
_DEG = 180.0 / math.pi


class Geo:
    """Conversions for one mission: env (x east, y north, units) ↔ lat/lon (deg)."""

    def __init__(self, lat0: float, lon0: float, alt0: float, metres_per_unit: float) -> None:
        self.lat0, self.lon0, self.alt0 = lat0, lon0, alt0
        self.mpu = metres_per_unit
        self.m_per_deg_lat = R_EARTH / _DEG
        self.m_per_deg_lon = R_EARTH * math.cos(math.radians(lat0)) / _DEG

    @classmethod
    def of(cls, mission) -> Geo:
        o = mission.world.origin
        return cls(o.lat, o.lon, o.alt, mission.world.metres_per_unit)

    def to_latlon(self, x, y):
        """Env units → (lat, lon) degrees; works on floats and numpy arrays."""
        return (self.lat0 + y * self.mpu / self.m_per_deg_lat,
                self.lon0 + x * self.mpu / self.m_per_deg_lon)

    def from_latlon(self, lat, lon):
        """(lat, lon) degrees → env units (x east, y north)."""
        return ((lon - self.lon0) * self.m_per_deg_lon / self.mpu,
                (lat - self.lat0) * self.m_per_deg_lat / self.mpu)

    def from_latlon_e7(self, lat_e7: int, lon_e7: int) -> tuple[float, float]:
        return self.from_latlon(lat_e7 * 1e-7, lon_e7 * 1e-7)


def psi_to_yaw(psi):
    """Math heading → compass yaw, radians in [0, 2π); floats and numpy arrays (and
    compiled into the SITL's telemetry kernel)."""
    return (0.5 * math.pi - psi) % (2.0 * math.pi)


def psi_to_yaw_deg(psi: float) -> float:
    """Math heading (rad) → compass yaw in degrees, [0, 360)."""
    return math.degrees(0.5 * math.pi - psi) % 360.0


def yaw_to_psi(yaw: float) -> float:
    """Compass yaw (rad) → math heading in [-π, π)."""
    a = 0.5 * math.pi - yaw
    return a - 2.0 * math.pi * math.floor((a + math.pi) / (2.0 * math.pi))


def body_to_ned(psi: float, fwd: float, right: float) -> tuple[float, float]:
    """A body-frame vector (x forward, y right) of a vehicle heading ψ → (north, east)."""
    yaw = 0.5 * math.pi - psi
    return (fwd * math.cos(yaw) - right * math.sin(yaw),
            fwd * math.sin(yaw) + right * math.cos(yaw))
