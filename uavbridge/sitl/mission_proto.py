"""The MAVLink mission protocol for mission, fence and rally items (upload, download,
clear, set current), one transfer at a time per vehicle, with the spec's ACK codes."""

from __future__ import annotations

from dataclasses import dataclass

from pymavlink.dialects.v20 import ardupilotmega as mav

from uavbridge.sitl.autopilot import DO_CHANGE_SPEED, MISSION_CMDS, NAV_FRAMES, NAV_WAYPOINT, MissionItem
from uavbridge.sitl.fence import CIRC_EX, FENCE_CMDS, POLY_IN, RALLY_CMD, fence_from_items

T_MISSION, T_FENCE, T_RALLY = (mav.MAV_MISSION_TYPE_MISSION, mav.MAV_MISSION_TYPE_FENCE,
                               mav.MAV_MISSION_TYPE_RALLY)
TYPES = (T_MISSION, T_FENCE, T_RALLY)
MAX_ITEMS = 1000
RETRY_S, RETRIES = 1.0, 5


@dataclass
class Upload:
    mtype: int
    count: int
    items: list
    addr: tuple
    sysid: int
    compid: int
    last_wall: float
    use_int: bool = True
    retries: int = 0


class MissionProtocol:
    """Per-vehicle protocol state. ``out(msg, addr)`` sends a reply to one peer."""

    def __init__(self, ap, out, geo) -> None:
        self.ap, self.out, self.geo = ap, out, geo
        self.up: Upload | None = None

    # -- helpers -------------------------------------------------------------------------
    def _ack(self, mtype: int, result: int, addr, sysid: int, compid: int) -> None:
        self.out(mav.MAVLink_mission_ack_message(sysid, compid, result, mtype), addr)

    def _request(self, u: Upload, seq: int) -> None:
        cls = mav.MAVLink_mission_request_int_message if u.use_int else mav.MAVLink_mission_request_message
        self.out(cls(u.sysid, u.compid, seq, u.mtype), u.addr)

    def stored(self, mtype: int) -> list[MissionItem]:
        items = self.ap.items[mtype]
        if mtype == T_MISSION and not self.ap.profile.is_px4:
            home = self._home_item()
            return [home] + items[1:] if items else [home]
        return items

    def _home_item(self) -> MissionItem:
        x, y, alt = self.ap.home
        lat, lon = self.geo.to_latlon(x, y)
        return MissionItem(0, mav.MAV_FRAME_GLOBAL, NAV_WAYPOINT, 0, 1, 0, 0, 0, 0,
                           int(round(lat * 1e7)), int(round(lon * 1e7)), self.ap.alt0 + alt, T_MISSION)

    # -- upload --------------------------------------------------------------------------
    def on_count(self, m, addr, wall: float) -> None:
        mtype = getattr(m, "mission_type", 0)
        if mtype not in TYPES:
            return self._ack(mtype, mav.MAV_MISSION_UNSUPPORTED, addr, m.get_srcSystem(), m.get_srcComponent())
        if m.count > MAX_ITEMS:
            return self._ack(mtype, mav.MAV_MISSION_NO_SPACE, addr, m.get_srcSystem(), m.get_srcComponent())
        if m.count == 0:
            self._store(mtype, [])
            self.up = None
            return self._ack(mtype, mav.MAV_MISSION_ACCEPTED, addr, m.get_srcSystem(), m.get_srcComponent())
        self.up = Upload(mtype, m.count, [], addr, m.get_srcSystem(), m.get_srcComponent(), wall)
        self._request(self.up, 0)

    def on_item(self, m, addr, wall: float, is_int: bool) -> None:
        u = self.up
        mtype = getattr(m, "mission_type", 0)
        if u is None or mtype != u.mtype:
            return  # not in a transfer of this type: ignore, as the spec says
        if m.seq != len(u.items):
            return self._request(u, len(u.items))  # out of order: ask again for what we need
        x, y = (m.x, m.y) if is_int else (int(round(m.x * 1e7)), int(round(m.y * 1e7)))
        it = MissionItem(m.seq, m.frame, m.command, m.current, m.autocontinue, m.param1, m.param2,
                         m.param3, m.param4, x, y, m.z, mtype)
        err = self._check(it)
        if err is not None:
            self.up = None
            return self._ack(mtype, err, addr, u.sysid, u.compid)
        u.items.append(it)
        u.last_wall, u.retries = wall, 0
        if len(u.items) < u.count:
            return self._request(u, len(u.items))
        if mtype == T_FENCE:
            fence, why = fence_from_items(u.items, self._xy, self.ap.mpu)
            if fence is None:
                self.ap.say(mav.MAV_SEVERITY_WARNING, f"Fence rejected: {why}")
                self.up = None
                return self._ack(mtype, mav.MAV_MISSION_INVALID_PARAM1, addr, u.sysid, u.compid)
        self._store(mtype, u.items)
        self.up = None
        self._ack(mtype, mav.MAV_MISSION_ACCEPTED, addr, u.sysid, u.compid)

    def _check(self, it: MissionItem) -> int | None:
        if it.mission_type == T_MISSION:
            if it.seq == 0 and not self.ap.profile.is_px4:
                return None  # ArduPilot's home slot: anything goes, it is replaced by home
            if it.command not in MISSION_CMDS:
                return mav.MAV_MISSION_UNSUPPORTED
            if it.frame not in NAV_FRAMES:
                return mav.MAV_MISSION_UNSUPPORTED_FRAME
        elif it.mission_type == T_FENCE:
            if it.command not in FENCE_CMDS:
                return mav.MAV_MISSION_UNSUPPORTED
        elif it.command != RALLY_CMD:
            return mav.MAV_MISSION_UNSUPPORTED
        if it.mission_type != T_MISSION or it.command != DO_CHANGE_SPEED:
            if it.frame not in NAV_FRAMES:
                return mav.MAV_MISSION_UNSUPPORTED_FRAME
        return None

    def _xy(self, it: MissionItem) -> tuple[float, float]:
        return self.geo.from_latlon_e7(it.x, it.y)

    def _store(self, mtype: int, items: list) -> None:
        ap = self.ap
        ap.items[mtype] = list(items)
        if mtype == T_MISSION:
            ap.current = ap.first_seq()
            ap.mission_changed = True
            ap.say(mav.MAV_SEVERITY_INFO, f"Mission: {len(items)} items")
        elif mtype == T_FENCE:
            ap.fence = fence_from_items(items, self._xy, ap.mpu)[0]
            ap.fence_fs = False
            ap.say(mav.MAV_SEVERITY_INFO, f"Fence: {len(items)} items")
        else:
            ap.say(mav.MAV_SEVERITY_INFO, f"Rally: {len(items)} points")

    def tick(self, wall: float) -> None:
        u = self.up
        if u is None or wall - u.last_wall < RETRY_S:
            return
        if u.retries >= RETRIES:
            self.up = None
            return self._ack(u.mtype, mav.MAV_MISSION_OPERATION_CANCELLED, u.addr, u.sysid, u.compid)
        u.retries += 1
        u.last_wall = wall
        self._request(u, len(u.items))

    # -- download, clear, current ------------------------------------------------------
    def on_request_list(self, m, addr) -> None:
        mtype = getattr(m, "mission_type", 0)
        if mtype not in TYPES:
            return self._ack(mtype, mav.MAV_MISSION_UNSUPPORTED, addr, m.get_srcSystem(), m.get_srcComponent())
        n = len(self.stored(mtype))
        self.out(mav.MAVLink_mission_count_message(m.get_srcSystem(), m.get_srcComponent(), n, mtype),
                 addr)

    def on_request(self, m, addr, is_int: bool) -> None:
        mtype = getattr(m, "mission_type", 0)
        items = self.stored(mtype) if mtype in TYPES else []
        if m.seq >= len(items):
            return self._ack(mtype, mav.MAV_MISSION_INVALID_SEQUENCE, addr, m.get_srcSystem(),
                             m.get_srcComponent())
        it = items[m.seq]
        cur = 1 if (mtype == T_MISSION and m.seq == self.ap.current) else 0
        if is_int:
            msg = mav.MAVLink_mission_item_int_message(
                m.get_srcSystem(), m.get_srcComponent(), m.seq, it.frame, it.command, cur,
                it.autocontinue, it.param1, it.param2, it.param3, it.param4, it.x, it.y, it.z, mtype)
        else:
            msg = mav.MAVLink_mission_item_message(
                m.get_srcSystem(), m.get_srcComponent(), m.seq, it.frame, it.command, cur,
                it.autocontinue, it.param1, it.param2, it.param3, it.param4, it.x * 1e-7, it.y * 1e-7,
                it.z, mtype)
        self.out(msg, addr)

    def on_clear_all(self, m, addr) -> None:
        mtype = getattr(m, "mission_type", 0)
        types = TYPES if mtype == mav.MAV_MISSION_TYPE_ALL else ((mtype,) if mtype in TYPES else ())
        if not types:
            return self._ack(mtype, mav.MAV_MISSION_UNSUPPORTED, addr, m.get_srcSystem(), m.get_srcComponent())
        for t in types:
            self._store(t, [])
        self._ack(mtype, mav.MAV_MISSION_ACCEPTED, addr, m.get_srcSystem(), m.get_srcComponent())

    def set_current(self, seq: int) -> bool:
        n = len(self.stored(T_MISSION))
        if not 0 <= seq < max(n, 1) or (seq == 0 and not self.ap.profile.is_px4 and n > 1):
            return False
        self.ap.current = seq
        self.ap.loiter_until = None
        self.ap.mission_changed = True
        return True


def default_fence(bounds, obstacles, geo, mpu: float) -> list:
    """World bounds as an inclusion polygon, obstacles (x, y, r) as exclusion circles:
    MISSION_TYPE_FENCE items."""
    b = bounds
    items = []
    corners = [(b.x.min, b.y.min), (b.x.max, b.y.min), (b.x.max, b.y.max), (b.x.min, b.y.max)]
    for x, y in corners:
        lat, lon = geo.to_latlon(x, y)
        items.append(MissionItem(len(items), mav.MAV_FRAME_GLOBAL, POLY_IN, 0, 1, 4, 0, 0, 0,
                                 int(round(lat * 1e7)), int(round(lon * 1e7)), 0.0, T_FENCE))
    for x, y, r in obstacles:
        lat, lon = geo.to_latlon(x, y)
        items.append(MissionItem(len(items), mav.MAV_FRAME_GLOBAL, CIRC_EX, 0, 1, r * mpu, 0, 0, 0,
                                 int(round(lat * 1e7)), int(round(lon * 1e7)), 0.0, T_FENCE))
    return items
