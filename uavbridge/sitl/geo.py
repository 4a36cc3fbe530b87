"""Env units ↔ WGS-84 and heading conventions.

A flat-earth tangent plane at the mission origin: exact enough over a few km (the error
at 5 km is < 2 m), and cheap enough to vectorize over all vehicles each tick.
"""

from __future__ import annotations

import math

import numpy as np

R_EARTH = 6378137.0
_DEG = 180.0 / math.pi


class Geo:
    """Conversions for one mission: env (x east, y north, units) ↔ lat/lon (deg)."""

    def __init__(self, lat0: float, lon0: float, alt0: float, metres_per_unit: float) -> None:
        self.lat0, self.lon0, self.alt0 = lat0, lon0, alt0
        self.mpu = metres_per_unit
        self._m_per_deg_lat = R_EARTH / _DEG
        self._m_per_deg_lon = R_EARTH * math.cos(math.radians(lat0)) / _DEG

    def to_latlon(self, x, y):
        """Env units → (lat, lon) degrees; works on floats and numpy arrays."""
        return (self.lat0 + y * self.mpu / self._m_per_deg_lat,
                self.lon0 + x * self.mpu / self._m_per_deg_lon)

    def from_latlon(self, lat, lon):
        """(lat, lon) degrees → env units (x east, y north)."""
        return ((lon - self.lon0) * self._m_per_deg_lon / self.mpu,
                (lat - self.lat0) * self._m_per_deg_lat / self.mpu)

    def from_latlon_e7(self, lat_e7: int, lon_e7: int) -> tuple[float, float]:
        return self.from_latlon(lat_e7 * 1e-7, lon_e7 * 1e-7)


def psi_to_yaw(psi):
    """Math heading (0 = east, CCW) → compass yaw (0 = north, CW), radians in [0, 2π)."""
    return np.mod(0.5 * np.pi - psi, 2.0 * np.pi)


def yaw_to_psi(yaw: float) -> float:
    """Compass yaw (rad) → math heading in [-π, π)."""
    a = 0.5 * math.pi - yaw
    return a - 2.0 * math.pi * math.floor((a + math.pi) / (2.0 * math.pi))
