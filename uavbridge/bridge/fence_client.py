"""Obstacles from the vehicles' geofence: download MISSION_TYPE_FENCE, keep the exclusion
circles, cross-check them with the mission's fixed obstacles."""

from __future__ import annotations

import math
import time

from pymavlink.dialects.v20 import ardupilotmega as mav

from uavbridge.bridge.commander import Commander
from uavbridge.mavlink.geo import Geo
from uavbridge.mission import Mission

T_FENCE = mav.MAV_MISSION_TYPE_FENCE


def download_fence(cmd: Commander, geo: Geo, i: int):
    """Vehicle ``i``'s fence exclusion circles as (x, y, r) in env units; None when no
    answer came within the commander's timeout."""
    link = cmd.link
    items: dict[int, object] = {}
    count = None
    end = time.monotonic() + cmd.timeout
    last = 0.0
    while time.monotonic() < end:
        now = time.monotonic()
        if now - last > 0.3:
            last = now
            if count is None:
                link.send(i, mav.MAVLink_mission_request_list_message(i + 1, 1, T_FENCE))
            else:
                for s in range(count):
                    if s not in items:
                        link.send(i, mav.MAVLink_mission_request_int_message(i + 1, 1, s, T_FENCE))
                        break
        for v, msg, _ in cmd.pump(0.01):
            if v != i:
                continue
            t = msg.get_type()
            if t == "MISSION_COUNT" and msg.mission_type == T_FENCE and count is None:
                count = msg.count
                last = 0.0
            elif t == "MISSION_ITEM_INT" and msg.mission_type == T_FENCE:
                items[msg.seq] = msg
                last = 0.0
        if count is not None and len(items) >= count:
            link.send(i, mav.MAVLink_mission_ack_message(i + 1, 1, 0, T_FENCE))
            out = []
            for s in range(count):
                it = items[s]
                if it.command == mav.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION:
                    x, y = geo.from_latlon_e7(it.x, it.y)
                    out.append((x, y, it.param1 / geo.mpu))
            return out
    return None


def fence_obstacles(mission: Mission, circles, max_obstacles: int, notes: list[str]) -> list:
    """The obstacles to fly with (at most ``max_obstacles``); what disagrees goes to ``notes``."""
    if circles is None:
        circles = [(c.x, c.y, c.radius) for c in mission.obstacles.fixed]
        notes.append("fence download failed: obstacles from the mission's fixed list only")
    for c in mission.obstacles.fixed:
        if not any(math.hypot(c.x - x, c.y - y) < 0.01 and abs(c.radius - r) < 0.01
                   for x, y, r in circles):
            notes.append(f"mission obstacle at ({c.x}, {c.y}) is not in the vehicles' fence")
    if len(circles) > max_obstacles:
        notes.append(f"fence has {len(circles)} exclusion circles, the mission at most "
                     f"{max_obstacles}: extra ones ignored")
    return circles[:max_obstacles]
