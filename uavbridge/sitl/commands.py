"""COMMAND_LONG / COMMAND_INT handling. Each handler returns a MAV_RESULT; the server
ACKs it to the requester. Anything not listed → MAV_RESULT_UNSUPPORTED."""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING

from pymavlink.dialects.v20 import ardupilotmega as mav

from uavbridge.sim.vehicle import S_ALT, S_X, S_Y
from uavbridge.sitl.geo import yaw_to_psi
from uavbridge.sitl.modes import Mode
from uavbridge.sitl.telemetry import COL, HOME_POSITION, ONE_SHOT

if TYPE_CHECKING:
    from uavbridge.sitl.server import Sitl

ACCEPTED, TEMP_REJECTED, DENIED = (mav.MAV_RESULT_ACCEPTED, mav.MAV_RESULT_TEMPORARILY_REJECTED,
                                   mav.MAV_RESULT_DENIED)
UNSUPPORTED, FAILED = mav.MAV_RESULT_UNSUPPORTED, mav.MAV_RESULT_FAILED
FORCE_MAGIC = 21196


class Cmd:
    """A COMMAND_LONG or COMMAND_INT, normalized: p1..p4 floats, lat/lon degrees or None,
    alt metres above the origin or None."""

    def __init__(self, m, is_int: bool, sitl: Sitl) -> None:
        self.command = m.command
        self.p = [m.param1, m.param2, m.param3, m.param4]
        self.result_param2 = 0  # a handler may set it (COMMAND_ACK.result_param2)
        self.is_int = is_int
        alt0 = sitl.geo.alt0
        rel = True
        if is_int:
            self.lat = m.x * 1e-7 if m.x else None
            self.lon = m.y * 1e-7 if m.y else None
            z = m.z
            rel = m.frame not in (mav.MAV_FRAME_GLOBAL, mav.MAV_FRAME_GLOBAL_INT)
        else:
            self.lat = m.param5 if m.param5 and math.isfinite(m.param5) else None
            self.lon = m.param6 if m.param6 and math.isfinite(m.param6) else None
            z = m.param7
            rel = not sitl.profile.is_px4  # PX4 reads COMMAND_LONG altitudes as AMSL
        self.p7 = m.param7 if not is_int else m.z
        self.alt = None if not math.isfinite(z) or (z == 0 and rel) else (z if rel else z - alt0)


def handle(sitl: Sitl, i: int, c: Cmd, addr) -> int:
    h = _HANDLERS.get(c.command)
    if h is None:
        return UNSUPPORTED
    return h(sitl, i, c, addr)


def _arm(sitl, i, c, addr):
    ap, s = sitl.aps[i], sitl.states[i]
    if c.p[0] == 1:
        ok, _ = ap.arm(s)
        return ACCEPTED if ok else FAILED
    if c.p[0] == 0:
        return ACCEPTED if ap.disarm(s, c.p[1] == FORCE_MAGIC) else FAILED
    return DENIED


def _takeoff(sitl, i, c, addr):
    ap, s = sitl.aps[i], sitl.states[i]
    if not ap.armed:
        ap.say(mav.MAV_SEVERITY_WARNING, "Takeoff refused: not armed")
        return FAILED
    alt = c.alt if c.alt is not None and c.alt > 0 else ap.params.get("takeoff_alt")
    ap.takeoff_alt = alt
    ap.set_mode(Mode.TAKEOFF, s)
    ap.takeoff_alt = alt
    return ACCEPTED


def _set_mode(sitl, i, c, addr):
    if not int(c.p[0]) & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
        return DENIED
    sub = int(c.p[2]) if sitl.profile.is_px4 else None
    mode = sitl.profile.decode(int(c.p[1]), sub)
    return sitl.request_mode(i, mode)


def _rtl(sitl, i, c, addr):
    return sitl.request_mode(i, Mode.RTL)


def _loiter_unlim(sitl, i, c, addr):
    ap, s = sitl.aps[i], sitl.states[i]
    if not ap.flying:
        return TEMP_REJECTED
    ap.set_mode(Mode.LOITER, s)
    _apply_point(sitl, i, c)
    if c.p[2] and math.isfinite(c.p[2]) and abs(c.p[2]) > 0:
        ap.radius_m = abs(c.p[2])
    return ACCEPTED


def _apply_point(sitl, i, c) -> None:
    ap = sitl.aps[i]
    if c.lat is not None and c.lon is not None:
        ap.centre = sitl.geo.from_latlon(c.lat, c.lon)
    if c.alt is not None:
        ap.alt_target = c.alt


def _reposition(sitl, i, c, addr):
    ap, s = sitl.aps[i], sitl.states[i]
    if not ap.flying:
        return TEMP_REJECTED
    if c.lat is None or c.lon is None:
        return DENIED
    if ap.mode is not Mode.GUIDED:
        if sitl.profile.is_px4 or int(c.p[1]) & mav.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE:
            ap.set_mode(Mode.GUIDED, s)
        else:
            return TEMP_REJECTED  # ArduPlane repositions only in GUIDED unless told to switch
    ap.heading_hold = None
    ap.sp = None
    _apply_point(sitl, i, c)
    if c.p[0] > 0 and math.isfinite(c.p[0]):
        ap.speed_override = c.p[0]
    if c.p[2] and math.isfinite(c.p[2]) and c.p[2] > 0:
        ap.radius_m = c.p[2]
    return ACCEPTED


def _change_speed(sitl, i, c, addr):
    ap = sitl.aps[i]
    if not (c.p[1] > 0 and math.isfinite(c.p[1])):
        return ACCEPTED if c.p[1] in (-1, -2) else DENIED  # -1/-2: no change / default
    ap.speed_override = c.p[1]
    return ACCEPTED


def _guided_only(fn):
    def h(sitl, i, c, addr):
        if sitl.aps[i].mode is not Mode.GUIDED:
            return FAILED
        return fn(sitl, i, c, addr)
    return h


def _g_speed(sitl, i, c, addr):
    if not (c.p[1] > 0 and math.isfinite(c.p[1])):
        return DENIED
    sitl.aps[i].speed_override = c.p[1]
    _guided_setpoint(sitl.aps[i])
    return ACCEPTED


def _g_alt(sitl, i, c, addr):
    if c.alt is None:
        return DENIED
    sitl.aps[i].alt_target = c.alt
    _guided_setpoint(sitl.aps[i])
    return ACCEPTED


def _g_heading(sitl, i, c, addr):
    if not math.isfinite(c.p[1]):
        return DENIED
    sitl.aps[i].sp = None
    sitl.aps[i].heading_hold = yaw_to_psi(math.radians(c.p[1]))
    _guided_setpoint(sitl.aps[i])
    return ACCEPTED


def _guided_setpoint(ap) -> None:
    # A heading/speed command is ArduPlane's guided setpoint: it arms the same
    # setpoint-timeout failsafe as a streamed SET_POSITION_TARGET (GUID_TIMEOUT).
    ap.sp_wall = (ap.sp_wall + [time.monotonic()])[-2:]
    ap.guided_cmd = True


def _request_message(sitl, i, c, addr):
    msgid = int(c.p[0])
    if msgid not in COL and msgid not in ONE_SHOT:
        return DENIED
    if msgid == HOME_POSITION and not sitl.aps[i].home_set:
        return TEMP_REJECTED
    sitl.pending_oneshot.append((i, msgid, addr))
    return ACCEPTED


def _request_capabilities(sitl, i, c, addr):
    if int(c.p[0]) != 1:
        return ACCEPTED
    sitl.pending_oneshot.append((i, 148, addr))
    return ACCEPTED


def _request_protocol(sitl, i, c, addr):
    sitl.pending_oneshot.append((i, 300, addr))
    return ACCEPTED


def _set_interval(sitl, i, c, addr):
    ok = sitl.sched.set_interval_us(i, int(c.p[0]), c.p[1], sitl.clock.tick)
    return ACCEPTED if ok else DENIED


def _get_interval(sitl, i, c, addr):
    msgid = int(c.p[0])
    if msgid not in COL:
        return DENIED
    sitl.reply(i, mav.MAVLink_message_interval_message(msgid, sitl.sched.interval_us(i, msgid)), addr)
    return ACCEPTED


def _get_home(sitl, i, c, addr):
    if not sitl.aps[i].home_set:
        return TEMP_REJECTED
    sitl.pending_oneshot.append((i, HOME_POSITION, addr))
    return ACCEPTED


def _set_home(sitl, i, c, addr):
    ap, s = sitl.aps[i], sitl.states[i]
    if c.p[0] == 1:
        ap.set_home(float(s[S_X]), float(s[S_Y]), float(s[S_ALT]))
    else:
        if c.lat is None or c.lon is None:
            return DENIED
        x, y = sitl.geo.from_latlon(c.lat, c.lon)
        ap.set_home(x, y, c.alt or 0.0)
    return ACCEPTED


def _set_current(sitl, i, c, addr):
    return ACCEPTED if sitl.missions[i].set_current(int(c.p[0])) else DENIED


SCENARIO_RESET = mav.MAV_CMD_USER_1  # 31010, SITL only (docs/sitl.md)


def _whole(x: float, lo: float) -> int | None:
    return int(x) if math.isfinite(x) and x == int(x) and x >= lo else None


def _scenario_reset(sitl, i, c, addr):
    """param1 episode i (≥ 0), param2 the set's size (≥ i+1; 0/NaN: i+1), param3 the seed
    (NaN: ``--seed``): the world of ``eval --episodes <param2> --seed <param3>``'s episode i."""
    ep = _whole(c.p[0], 0)
    of = ep + 1 if ep is not None and (not math.isfinite(c.p[1]) or c.p[1] == 0) else _whole(c.p[1], 1)
    seed = None if not math.isfinite(c.p[2]) else _whole(c.p[2], 0)
    if ep is None or of is None or ep >= of or (math.isfinite(c.p[2]) and seed is None):
        sitl.aps[i].say(mav.MAV_SEVERITY_WARNING, "Scenario reset refused: param1 episode, "
                        "param2 episodes > param1, param3 seed must be whole numbers ≥ 0")
        return DENIED
    sitl.reset_episode(ep, of, seed)
    return ACCEPTED


LOCKSTEP = mav.MAV_CMD_USER_2  # 31011, SITL only (docs/sitl.md)


def _lockstep(sitl, i, c, addr):
    """param1: run until this vehicle time (ms, whole; 0: hold at the current tick), then
    hold sim time until the next grant; −1: free-run again. The ACK's result_param2 is the
    vehicle time (ms) the SITL will hold at."""
    h = c.p[0]
    if h == -1:
        sitl.lockstep_off("client")
        return ACCEPTED
    if _whole(h, 0) is None:
        sitl.aps[i].say(mav.MAV_SEVERITY_WARNING, "Lockstep refused: param1 ms >= 0 or -1")
        return DENIED
    c.result_param2 = sitl.lockstep_grant(int(h))
    return ACCEPTED


_HANDLERS = {
    SCENARIO_RESET: _scenario_reset,                         # 31010, SITL only
    LOCKSTEP: _lockstep,                                     # 31011, SITL only
    mav.MAV_CMD_COMPONENT_ARM_DISARM: _arm,                  # 400
    mav.MAV_CMD_NAV_TAKEOFF: _takeoff,                       # 22
    mav.MAV_CMD_DO_SET_MODE: _set_mode,                      # 176
    mav.MAV_CMD_NAV_RETURN_TO_LAUNCH: _rtl,                  # 20
    mav.MAV_CMD_NAV_LOITER_UNLIM: _loiter_unlim,             # 17
    mav.MAV_CMD_DO_REPOSITION: _reposition,                  # 192
    mav.MAV_CMD_DO_CHANGE_SPEED: _change_speed,              # 178
    mav.MAV_CMD_GUIDED_CHANGE_SPEED: _guided_only(_g_speed),     # 43000
    mav.MAV_CMD_GUIDED_CHANGE_ALTITUDE: _guided_only(_g_alt),    # 43001
    mav.MAV_CMD_GUIDED_CHANGE_HEADING: _guided_only(_g_heading),  # 43002
    mav.MAV_CMD_REQUEST_MESSAGE: _request_message,           # 512
    mav.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: _request_capabilities,  # 520
    mav.MAV_CMD_REQUEST_PROTOCOL_VERSION: _request_protocol,  # 519
    mav.MAV_CMD_SET_MESSAGE_INTERVAL: _set_interval,         # 511
    mav.MAV_CMD_GET_MESSAGE_INTERVAL: _get_interval,         # 510
    mav.MAV_CMD_GET_HOME_POSITION: _get_home,                # 410
    mav.MAV_CMD_DO_SET_HOME: _set_home,                      # 179
    mav.MAV_CMD_DO_SET_MISSION_CURRENT: _set_current,        # 224
}
