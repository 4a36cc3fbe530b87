"""Geofence geometry from MISSION_TYPE_FENCE items, and the breach test.

Served by default: the world bounds as one inclusion polygon and every obstacle of the
mission as an exclusion circle — the same obstacles the env draws.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from pymavlink.dialects.v20 import ardupilotmega as mav

POLY_IN = mav.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION   # 5001
POLY_EX = mav.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION   # 5002
CIRC_IN = mav.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION           # 5003
CIRC_EX = mav.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION           # 5004
FENCE_CMDS = (POLY_IN, POLY_EX, CIRC_IN, CIRC_EX)
RALLY_CMD = mav.MAV_CMD_NAV_RALLY_POINT                    # 5100


@dataclass
class Fence:
    """Shapes in env units (x east, y north)."""

    inc_polys: list[list[tuple[float, float]]] = field(default_factory=list)
    exc_polys: list[list[tuple[float, float]]] = field(default_factory=list)
    inc_circles: list[tuple[float, float, float]] = field(default_factory=list)
    exc_circles: list[tuple[float, float, float]] = field(default_factory=list)

    @property
    def empty(self) -> bool:
        return not (self.inc_polys or self.exc_polys or self.inc_circles or self.exc_circles)

    def breach(self, x: float, y: float) -> str | None:
        """What is breached at (x, y), or None."""
        for k, (cx, cy, r) in enumerate(self.exc_circles):
            if (x - cx) ** 2 + (y - cy) ** 2 < r * r:
                return f"exclusion circle {k}"
        for k, poly in enumerate(self.exc_polys):
            if _inside(x, y, poly):
                return f"exclusion polygon {k}"
        for k, (cx, cy, r) in enumerate(self.inc_circles):
            if (x - cx) ** 2 + (y - cy) ** 2 > r * r:
                return f"inclusion circle {k}"
        for k, poly in enumerate(self.inc_polys):
            if not _inside(x, y, poly):
                return f"inclusion polygon {k}"
        return None


def _inside(x: float, y: float, poly: list[tuple[float, float]]) -> bool:
    """Even-odd ray casting."""
    inside = False
    n = len(poly)
    for i in range(n):
        x1, y1 = poly[i]
        x2, y2 = poly[(i + 1) % n]
        if (y1 > y) != (y2 > y) and x < x1 + (y - y1) * (x2 - x1) / (y2 - y1):
            inside = not inside
    return inside


def fence_from_items(items, to_xy, mpu: float) -> tuple[Fence | None, str | None]:
    """Items (MissionItem) → Fence, or (None, why) when a polygon is malformed."""
    f = Fence()
    i = 0
    while i < len(items):
        it = items[i]
        if it.command in (CIRC_IN, CIRC_EX):
            if not (it.param1 > 0 and math.isfinite(it.param1)):
                return None, f"item {i}: circle radius must be > 0"
            x, y = to_xy(it)
            (f.inc_circles if it.command == CIRC_IN else f.exc_circles).append(
                (x, y, it.param1 / mpu))
            i += 1
            continue
        n = int(it.param1)
        if n < 3 or i + n > len(items) or any(items[j].command != it.command for j in range(i, i + n)):
            return None, f"item {i}: polygon needs {max(n, 3)} vertices of one type"
        poly = [to_xy(items[j]) for j in range(i, i + n)]
        (f.inc_polys if it.command == POLY_IN else f.exc_polys).append(poly)
        i += n
    return f, None

