"""COMMAND_LONG / COMMAND_INT handling. Each handler returns a MAV_RESULT; the server
ACKs it to the requester. Anything not listed → MAV_RESULT_UNSUPPORTED."""

from __future__ import annotations

import math
import time

from pymavlink.dialects.v20 import ardupilotmega as mav

from uavbridge.sim.vehicle import S_ALT, S_X, S_Y
from uavbridge.mavlink.geo import yaw_to_psi
from uavbridge.mavlink.modes import Mode
from uavbridge.sitl.autopilot import Autopilot
from uavbridge.sitl.context import HandlerContext
from uavbridge.sitl.telemetry import AUTOPILOT_VERSION, COL, HOME_POSITION, ONE_SHOT, PROTOCOL_VERSION


ACCEPTED, TEMP_REJECTED, DENIED = (mav.MAV_RESULT_ACCEPTED, mav.MAV_RESULT_TEMPORARILY_REJECTED,
                                   mav.MAV_RESULT_DENIED)
UNSUPPORTED, FAILED = mav.MAV_RESULT_UNSUPPORTED, mav.MAV_RESULT_FAILED
FORCE_MAGIC = 21196
INT32_MAX = 2**31 - 1


class Cmd:
    """A COMMAND_LONG or COMMAND_INT, normalized: p1..p4 floats, lat/lon degrees or None,
    alt metres above the origin or None."""

    def __init__(self, m, is_int: bool, ctx: HandlerContext) -> None:
        self.command = m.command
        self.p = [m.param1, m.param2, m.param3, m.param4]
        self.result_param2 = 0  # a handler may set it (COMMAND_ACK.result_param2)
        self.is_int = is_int
        alt0 = ctx.geo.alt0
        rel = True
        if is_int:  # 0 or INT32_MAX: not given
            self.lat = m.x * 1e-7 if m.x not in (0, INT32_MAX) else None
            self.lon = m.y * 1e-7 if m.y not in (0, INT32_MAX) else None
            z = m.z
            rel = m.frame not in (mav.MAV_FRAME_GLOBAL, mav.MAV_FRAME_GLOBAL_INT)
        else:
            self.lat = m.param5 if m.param5 and math.isfinite(m.param5) else None
            self.lon = m.param6 if m.param6 and math.isfinite(m.param6) else None
            z = m.param7
            rel = not ctx.profile.is_px4  # PX4 reads COMMAND_LONG altitudes as AMSL
        self.p7 = m.param7 if not is_int else m.z
        self.alt = None if not math.isfinite(z) or (z == 0 and rel) else (z if rel else z - alt0)


def handle(ctx: HandlerContext, i: int, c: Cmd, addr) -> int:
    h = _HANDLERS.get(c.command)
    if h is None:
        return UNSUPPORTED
    return h(ctx, i, c, addr)


def request_mode(ctx: HandlerContext, i: int, mode: Mode | None) -> int:
    """A mode change asked over MAVLink (DO_SET_MODE, SET_MODE, RTL) → MAV_RESULT."""
    ap, s = ctx.aps[i], ctx.states[i]
    if mode is None:
        return DENIED
    if mode is Mode.OFFBOARD and not _setpoints_streaming(ap):
        ap.say(mav.MAV_SEVERITY_WARNING, "Offboard refused: no setpoint in the last 0.5 s")
        return DENIED
    ap.set_mode(mode, s)
    return ACCEPTED


def _setpoints_streaming(ap: Autopilot) -> bool:
    # As PX4: a setpoint within the last 0.5 s (the > 2 Hz rule); the stream must then
    # keep up or the setpoint timeout drops it to HOLD.
    t = ap.sp_wall
    return ap.sp is not None and bool(t) and time.monotonic() - t[-1] < 0.5


def _arm(ctx, i, c, addr):
    ap, s = ctx.aps[i], ctx.states[i]
    if c.p[0] == 1:
        ok, _ = ap.arm(s)
        return ACCEPTED if ok else FAILED
    if c.p[0] == 0:
        return ACCEPTED if ap.disarm(s, c.p[1] == FORCE_MAGIC) else FAILED
    return DENIED


def _takeoff(ctx, i, c, addr):
    ap, s = ctx.aps[i], ctx.states[i]
    if not ap.armed:
        ap.say(mav.MAV_SEVERITY_WARNING, "Takeoff refused: not armed")
        return FAILED
    alt = c.alt if c.alt is not None and c.alt > 0 else ap.params.get("takeoff_alt")
    ap.takeoff_alt = alt
    ap.set_mode(Mode.TAKEOFF, s)
    ap.takeoff_alt = alt
    return ACCEPTED


def _set_mode(ctx, i, c, addr):
    if not int(c.p[0]) & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
        return DENIED
    sub = int(c.p[2]) if ctx.profile.is_px4 else None
    mode = ctx.profile.decode(int(c.p[1]), sub)
    return request_mode(ctx, i, mode)


def _rtl(ctx, i, c, addr):
    return request_mode(ctx, i, Mode.RTL)


def _loiter_unlim(ctx, i, c, addr):
    ap, s = ctx.aps[i], ctx.states[i]
    if not ap.flying:
        return TEMP_REJECTED
    ap.set_mode(Mode.LOITER, s)
    _apply_point(ctx, i, c)
    if c.p[2] and math.isfinite(c.p[2]) and abs(c.p[2]) > 0:
        ap.radius_m = abs(c.p[2])
    return ACCEPTED


def _apply_point(ctx, i, c) -> None:
    ap = ctx.aps[i]
    if c.lat is not None and c.lon is not None:
        ap.centre = ctx.geo.from_latlon(c.lat, c.lon)
    if c.alt is not None:
        ap.alt_target = c.alt


def _reposition(ctx, i, c, addr):
    ap, s = ctx.aps[i], ctx.states[i]
    if not ap.flying:
        return TEMP_REJECTED
    px4 = ctx.profile.is_px4
    if c.lat is None or c.lon is None:
        if not px4:
            return DENIED
        # PX4: NaN lat/lon means "here" — QGC's change altitude (altitude given) keeps the
        # point being held, its pause (all NaN) holds where the vehicle is now
        holding = ap.mode in (Mode.GUIDED, Mode.LOITER) and c.alt is not None
        x, y = ap.centre if holding else (float(s[S_X]), float(s[S_Y]))
        c.lat, c.lon = ctx.geo.to_latlon(x, y)
        if c.alt is None:
            c.alt = float(s[S_ALT])
    if ap.mode is not Mode.GUIDED:
        if px4 or int(c.p[1]) & mav.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE:
            ap.set_mode(Mode.GUIDED, s)
        else:
            return TEMP_REJECTED  # ArduPlane repositions only in GUIDED unless told to switch
    ap.heading_hold = None
    ap.sp = None
    _apply_point(ctx, i, c)
    if c.p[0] > 0 and math.isfinite(c.p[0]):
        ap.speed_override = c.p[0]
    if c.p[2] and math.isfinite(c.p[2]) and c.p[2] > 0:
        ap.radius_m = c.p[2]
    return ACCEPTED


def _mission_start(ctx, i, c, addr):
    """ArduPlane: AUTO, mission or not (it circles without one). PX4: Mission mode and
    arm, DENIED without a valid mission ("Mission start denied! No valid mission")."""
    ap, s = ctx.aps[i], ctx.states[i]
    if ctx.profile.is_px4:
        if not ap.has_nav:
            ap.say(mav.MAV_SEVERITY_CRITICAL, "Mission start denied! No valid mission")
            return DENIED
        if not ap.arm(s)[0]:
            return TEMP_REJECTED
    ap.set_mode(Mode.AUTO, s)
    return ACCEPTED


def _change_speed(ctx, i, c, addr):
    ap = ctx.aps[i]
    if not (c.p[1] > 0 and math.isfinite(c.p[1])):
        return ACCEPTED if c.p[1] in (-1, -2) else DENIED  # -1/-2: no change / default
    ap.speed_override = c.p[1]
    return ACCEPTED


def _guided_only(fn):
    def h(ctx, i, c, addr):
        if ctx.aps[i].mode is not Mode.GUIDED:
            return FAILED
        return fn(ctx, i, c, addr)
    return h


def _g_speed(ctx, i, c, addr):
    if not (c.p[1] > 0 and math.isfinite(c.p[1])):
        return DENIED
    ctx.aps[i].speed_override = c.p[1]
    _guided_setpoint(ctx.aps[i])
    return ACCEPTED


def _g_alt(ctx, i, c, addr):
    if c.alt is None:
        return DENIED
    ctx.aps[i].alt_target = c.alt
    _guided_setpoint(ctx.aps[i])
    return ACCEPTED


def _g_heading(ctx, i, c, addr):
    if not math.isfinite(c.p[1]):
        return DENIED
    ap = ctx.aps[i]
    ap.sp = None
    ap.heading_hold = yaw_to_psi(math.radians(c.p[1]))
    # ArduPlane: param1 0 = course over ground, 1 = heading; the bank is limited to
    # atan(param3 / g), param3 (m/s²) floored at 0.05 — a client that sends 0 barely turns
    ap.heading_on_course = c.p[0] != mav.HEADING_TYPE_HEADING
    ap.heading_accel = max(c.p[2], 0.05) if math.isfinite(c.p[2]) else 0.05
    _guided_setpoint(ctx.aps[i])
    return ACCEPTED


def _guided_setpoint(ap) -> None:
    # A heading/speed command is ArduPlane's guided setpoint: it arms the same
    # setpoint-timeout failsafe as a streamed SET_POSITION_TARGET (GUID_TIMEOUT).
    ap.sp_wall = (ap.sp_wall + [time.monotonic()])[-2:]
    ap.guided_cmd = True


def _request_message(ctx, i, c, addr):
    msgid = int(c.p[0])
    if msgid not in COL and msgid not in ONE_SHOT:
        return DENIED
    if msgid == HOME_POSITION and not ctx.aps[i].home_set:
        return TEMP_REJECTED
    ctx.pending_oneshot.append((i, msgid, addr))
    return ACCEPTED


def _request_capabilities(ctx, i, c, addr):
    if int(c.p[0]) != 1:
        return ACCEPTED
    ctx.pending_oneshot.append((i, AUTOPILOT_VERSION, addr))
    return ACCEPTED


def _request_protocol(ctx, i, c, addr):
    ctx.pending_oneshot.append((i, PROTOCOL_VERSION, addr))
    return ACCEPTED


def _set_interval(ctx, i, c, addr):
    ok = ctx.sched.set_interval_us(i, int(c.p[0]), c.p[1], ctx.clock.tick)
    return ACCEPTED if ok else DENIED


def _get_interval(ctx, i, c, addr):
    msgid = int(c.p[0])
    if msgid not in COL:
        return DENIED
    ctx.reply(i, mav.MAVLink_message_interval_message(msgid, ctx.sched.interval_us(i, msgid)), addr)
    return ACCEPTED


def _get_home(ctx, i, c, addr):
    if not ctx.aps[i].home_set:
        return TEMP_REJECTED
    ctx.pending_oneshot.append((i, HOME_POSITION, addr))
    return ACCEPTED


def _set_home(ctx, i, c, addr):
    ap, s = ctx.aps[i], ctx.states[i]
    if c.p[0] == 1:
        ap.set_home(float(s[S_X]), float(s[S_Y]), float(s[S_ALT]))
    else:
        if c.lat is None or c.lon is None:
            return DENIED
        x, y = ctx.geo.from_latlon(c.lat, c.lon)
        ap.set_home(x, y, c.alt or 0.0)
    return ACCEPTED


def _set_current(ctx, i, c, addr):
    return ACCEPTED if ctx.missions[i].set_current(int(c.p[0])) else DENIED


SCENARIO_RESET = mav.MAV_CMD_USER_1  # 31010, SITL only (docs/sitl.md)


def _whole(x: float, lo: float) -> int | None:
    return int(x) if math.isfinite(x) and x == int(x) and x >= lo else None


def _scenario_reset(ctx, i, c, addr):
    """param1 episode i (≥ 0), param2 the set's size (≥ i+1; 0/NaN: i+1), param3 the seed
    (NaN: ``--seed``): the world of ``eval --episodes <param2> --seed <param3>``'s episode i.
    The ACK's result_param2 says which vehicle flies it: 1 the env twin, 0 the realistic one
    (the bridge's shield predicts that one)."""
    ep = _whole(c.p[0], 0)
    of = ep + 1 if ep is not None and (not math.isfinite(c.p[1]) or c.p[1] == 0) else _whole(c.p[1], 1)
    seed = None if not math.isfinite(c.p[2]) else _whole(c.p[2], 0)
    if ep is None or of is None or ep >= of or (math.isfinite(c.p[2]) and seed is None):
        ctx.aps[i].say(mav.MAV_SEVERITY_WARNING, "Scenario reset refused: param1 episode, "
                        "param2 episodes > param1, param3 seed must be whole numbers ≥ 0")
        return DENIED
    ctx.control.reset_episode(ep, of, seed)
    c.result_param2 = int(ctx.control.flies_env_step())
    return ACCEPTED


LOCKSTEP = mav.MAV_CMD_USER_2  # 31011, SITL only (docs/sitl.md)


def _lockstep(ctx, i, c, addr):
    """param1: run until this vehicle time (ms, whole; 0: hold at the current tick), then
    hold sim time until the next grant; −1: free-run again. The ACK's result_param2 is the
    vehicle time (ms) the SITL will hold at."""
    h = c.p[0]
    if h == -1:
        ctx.control.lockstep_off("client")
        return ACCEPTED
    if _whole(h, 0) is None:
        ctx.aps[i].say(mav.MAV_SEVERITY_WARNING, "Lockstep refused: param1 ms >= 0 or -1")
        return DENIED
    c.result_param2 = ctx.control.lockstep_grant(int(h))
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
    mav.MAV_CMD_MISSION_START: _mission_start,               # 300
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
