"""Env units ↔ WGS-84: the flat-earth tangent plane at the mission origin (the SITL's too)."""

from __future__ import annotations

import math

R_EARTH = 6378137.0
_DEG = 180.0 / math.pi


class Geo:
    def __init__(self, lat0: float, lon0: float, alt0: float, mpu: float) -> None:
        self.lat0, self.lon0, self.alt0, self.mpu = lat0, lon0, alt0, mpu
        self.m_lat = R_EARTH / _DEG
        self.m_lon = R_EARTH * math.cos(math.radians(lat0)) / _DEG

    @classmethod
    def of(cls, mission) -> Geo:
        o = mission.world.origin
        return cls(o.lat, o.lon, o.alt, mission.world.metres_per_unit)

    def to_latlon(self, x: float, y: float) -> tuple[float, float]:
        return self.lat0 + y * self.mpu / self.m_lat, self.lon0 + x * self.mpu / self.m_lon

    def from_e7(self, lat_e7: int, lon_e7: int) -> tuple[float, float]:
        return ((lon_e7 * 1e-7 - self.lon0) * self.m_lon / self.mpu,
                (lat_e7 * 1e-7 - self.lat0) * self.m_lat / self.mpu)


def yaw_to_psi(yaw: float) -> float:
    """Compass yaw (rad, 0 north, CW) → math heading (0 east, CCW) in [-π, π)."""
    a = 0.5 * math.pi - yaw
    return a - 2.0 * math.pi * math.floor((a + math.pi) / (2.0 * math.pi))


def psi_to_yaw_deg(psi: float) -> float:
    return math.degrees(0.5 * math.pi - psi) % 360.0
