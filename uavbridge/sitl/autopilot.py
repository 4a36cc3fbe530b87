"""One vehicle's autopilot: arming, modes, guidance, mission progress, failsafes.

Guidance turns the mode into the shared model's setpoint (heading, speed, altitude);
the server steps all vehicles at once with ``step_batch``. Physical things (flight,
battery, fence, mission timers) run on sim time; link things (GCS heartbeat loss,
setpoint stream rate and timeout) on the wall clock, because the link is real.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mav

from uavbridge.sim.vehicle import L_VMIN, S_ALT, S_PSI, S_V, S_X, S_Y, max_turn_rate
from uavbridge.sitl.fence import Fence
from uavbridge.mavlink.modes import WINGS_LEVEL, Mode, Profile
from uavbridge.sitl.params import ParamTable

SEV_INFO, SEV_NOTICE, SEV_WARNING, SEV_CRITICAL = (mav.MAV_SEVERITY_INFO, mav.MAV_SEVERITY_NOTICE,
                                                   mav.MAV_SEVERITY_WARNING, mav.MAV_SEVERITY_CRITICAL)
NAV_WAYPOINT, NAV_LOITER_UNLIM = mav.MAV_CMD_NAV_WAYPOINT, mav.MAV_CMD_NAV_LOITER_UNLIM
NAV_LOITER_TURNS, NAV_LOITER_TIME = mav.MAV_CMD_NAV_LOITER_TURNS, mav.MAV_CMD_NAV_LOITER_TIME
NAV_RTL, NAV_LAND = mav.MAV_CMD_NAV_RETURN_TO_LAUNCH, mav.MAV_CMD_NAV_LAND
NAV_TAKEOFF, DO_CHANGE_SPEED = mav.MAV_CMD_NAV_TAKEOFF, mav.MAV_CMD_DO_CHANGE_SPEED
MISSION_CMDS = {NAV_WAYPOINT, NAV_LOITER_UNLIM, NAV_LOITER_TURNS, NAV_LOITER_TIME, NAV_RTL,
                NAV_LAND, NAV_TAKEOFF, DO_CHANGE_SPEED}
_REL_FRAMES = {mav.MAV_FRAME_GLOBAL_RELATIVE_ALT, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
               mav.MAV_FRAME_GLOBAL_TERRAIN_ALT, mav.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT}
_AMSL_FRAMES = {mav.MAV_FRAME_GLOBAL, mav.MAV_FRAME_GLOBAL_INT}
NAV_FRAMES = _REL_FRAMES | _AMSL_FRAMES | {mav.MAV_FRAME_MISSION}
# ArduPlane FS_LONG_ACTN (ArduPlane/defines.h failsafe_action_long) and the modes in which
# Continue means carry on (elsewhere it means RTL)
FS_LONG_CONTINUE, FS_LONG_RTL, FS_LONG_GLIDE, FS_LONG_PARACHUTE = 0, 1, 2, 3
_APM_AUTO_MODES = {Mode.AUTO, Mode.RTL, Mode.LOITER, Mode.GUIDED, Mode.OFFBOARD}


@dataclass
class MissionItem:
    seq: int
    frame: int
    command: int
    current: int
    autocontinue: int
    param1: float
    param2: float
    param3: float
    param4: float
    x: int   # lat degE7 (or a local/mission value)
    y: int   # lon degE7
    z: float
    mission_type: int = 0


@dataclass
class Setpoint:
    """A streamed SET_POSITION_TARGET_*: velocity NED (m/s) and/or a position (env, m)."""

    vel: tuple[float, float, float] | None = None
    pos: tuple[float, float, float | None] | None = None  # x, y env units; alt m (None = keep)


@dataclass
class Autopilot:
    idx: int
    sysid: int
    profile: Profile
    params: ParamTable
    lim: np.ndarray          # packed uav limits (env units)
    mpu: float
    alt0: float              # ground altitude AMSL of the origin, m
    tick_dt: float
    geo: object = None       # uavbridge.mavlink.geo.Geo
    armed: bool = False
    flying: bool = False
    mode: Mode = Mode.MANUAL
    home: tuple[float, float, float] = (0.0, 0.0, 0.0)  # x, y env; alt m above origin
    home_set: bool = False
    # guidance targets
    centre: tuple[float, float] = (0.0, 0.0)
    radius_m: float | None = None  # loiter radius override (command), None: parameter
    alt_target: float = 0.0
    heading_hold: float | None = None        # GUIDED heading (math psi), None: circle centre
    hold_psi: float = 0.0                    # a WINGS_LEVEL mode's heading (its entry heading)
    speed_override: float | None = None      # DO_CHANGE_SPEED, m/s
    takeoff_alt: float = 0.0
    takeoff_psi: float = 0.0
    sp: Setpoint | None = None
    sp_wall: list[float] = field(default_factory=list)  # wall times of the last setpoints
    guided_cmd: bool = False  # a GUIDED heading/speed/altitude command is in force
    # mission (items per type), progress
    items: dict[int, list[MissionItem]] = field(default_factory=lambda: {0: [], 1: [], 2: []})
    current: int = 0
    loiter_until: float | None = None
    reached: int = -1
    fence: Fence = field(default_factory=Fence)
    # battery and failsafes
    consumed_mah: float = 0.0
    gcs_last_wall: float | None = None
    gcs_fs: bool = False
    fence_fs: bool = False
    batt_fs: bool = False
    events: list[tuple[int, str]] = field(default_factory=list)
    mission_changed: bool = False
    home_changed: bool = False

    # -- helpers -------------------------------------------------------------------------
    def say(self, severity: int, text: str) -> None:
        self.events.append((severity, text[:50]))

    def cruise_mps(self) -> float:
        v = self.speed_override if self.speed_override is not None else self.params.get("airspeed_cruise")
        return min(max(v, self.params.get("airspeed_min")), self.params.get("airspeed_max"))

    def loiter_r_units(self, s: np.ndarray) -> float:
        r = (self.radius_m if self.radius_m else self.params.get("loiter_radius")) / self.mpu
        v = max(s[S_V], self.lim[L_VMIN])
        return max(r, 1.2 * v / max_turn_rate(v, self.lim))  # never tighter than it can turn

    @property
    def healthy(self) -> bool:
        return not self.params.get("sim_gps_disable")

    @property
    def has_nav(self) -> bool:
        return any(it.command in MISSION_CMDS for it in self._mission())

    def _mission(self) -> list[MissionItem]:
        return self.items[0]

    def first_seq(self) -> int:
        return 0 if self.profile.is_px4 else 1  # ArduPilot's item 0 is home

    def item_xy(self, it: MissionItem, s: np.ndarray, geo) -> tuple[float, float]:
        if it.x == 0 and it.y == 0:
            return float(s[S_X]), float(s[S_Y])
        return geo.from_latlon_e7(it.x, it.y)

    def item_alt(self, it: MissionItem, s: np.ndarray) -> float:
        if it.frame in _AMSL_FRAMES:
            return it.z - self.alt0
        if it.z == 0 and it.command != NAV_TAKEOFF:
            return float(s[S_ALT])
        return it.z

    # -- modes ----------------------------------------------------------------------------
    def set_mode(self, mode: Mode, s: np.ndarray, why: str = "") -> None:
        if mode in (Mode.LOITER, Mode.CIRCLE) or mode in WINGS_LEVEL \
                or (mode is Mode.GUIDED and self.mode is not Mode.GUIDED):
            self.centre = (float(s[S_X]), float(s[S_Y]))
            self.alt_target = float(s[S_ALT]) if self.flying else self.params.get("takeoff_alt")
            self.radius_m = None
            self.heading_hold = None
            self.sp = None
            self.guided_cmd = False
        if mode in WINGS_LEVEL:
            self.hold_psi = float(s[S_PSI])
        if mode is Mode.RTL:
            self.alt_target = self.params.get("rtl_alt")
            self.centre = self._rtl_point(s)
            self.radius_m = None
        if mode is Mode.TAKEOFF:
            if not self.takeoff_alt:
                self.takeoff_alt = self.params.get("takeoff_alt")
            self.takeoff_psi = float(s[S_PSI])
        if mode is Mode.AUTO:
            self.current = max(self.current, self.first_seq())
            self.loiter_until = None
        if mode is Mode.OFFBOARD:
            self.alt_target = float(s[S_ALT])
        if mode is not self.mode:
            self.mode = mode
            self.say(SEV_INFO, f"Mode {self.profile.mode_name(mode)}" + (f" ({why})" if why else ""))

    def _rtl_point(self, s: np.ndarray) -> tuple[float, float]:
        best, pts = None, [(self.home[0], self.home[1])]
        pts += [self._rally_xy(it) for it in self.items[2]]
        for p in pts:
            d = (p[0] - s[S_X]) ** 2 + (p[1] - s[S_Y]) ** 2
            if best is None or d < best[0]:
                best = (d, p)
        return best[1]

    def _rally_xy(self, it: MissionItem) -> tuple[float, float]:
        return self.geo.from_latlon_e7(it.x, it.y)

    # -- arming -----------------------------------------------------------------------------
    def arm(self, s: np.ndarray) -> tuple[bool, str]:
        if self.armed:
            return True, ""
        if self.params.get("arming_check") and not self.healthy:
            self.say(SEV_CRITICAL, "PreArm: GPS: no fix")
            return False, "gps"
        self.armed = True
        if not self.home_set or not self.flying:
            self.set_home(float(s[S_X]), float(s[S_Y]), float(s[S_ALT]))
        self.say(SEV_INFO, "Arming motors")
        return True, ""

    def disarm(self, s: np.ndarray, force: bool) -> bool:
        if not self.armed:
            return True
        if self.flying and not force:
            self.say(SEV_WARNING, "Disarm refused: flying (force with 21196)")
            return False
        self.armed = False
        if self.flying:  # forced disarm in the air: it falls
            self.flying = False
            s[S_ALT] = 0.0
            self.say(SEV_CRITICAL, "Disarmed in flight: crashed")
        else:
            self.say(SEV_INFO, "Disarming motors")
        return True

    def set_home(self, x: float, y: float, alt: float) -> None:
        self.home = (x, y, alt)
        self.home_set = True
        self.home_changed = True

    # -- guidance: mode → (heading, speed, altitude) ---------------------------------------
    def guidance(self, s: np.ndarray, sim_t: float, geo) -> tuple[float, float, float]:
        """The setpoint for this tick; also advances takeoff and mission progress."""
        m = self.mode
        v = self.cruise_mps() / self.mpu
        if m is Mode.TAKEOFF:
            if s[S_ALT] >= self.takeoff_alt - 0.5:
                self.say(SEV_INFO, "Takeoff complete")
                self.set_mode(Mode.LOITER, s)
            else:
                return self.takeoff_psi, v, self.takeoff_alt
        if m is Mode.AUTO:
            return self._auto(s, sim_t, geo, v)
        if self.sp is not None and (m is Mode.OFFBOARD or (m is Mode.GUIDED and not self.profile.is_px4)):
            return self._offboard(s, v)
        if m is Mode.GUIDED and self.heading_hold is not None:
            return self.heading_hold, v, self.alt_target
        if m is Mode.MANUAL:
            return float(s[S_PSI]), v, float(s[S_ALT])
        if m in WINGS_LEVEL:  # no stick input ever arrives: wings level, trimmed
            return self.hold_psi, v, self.alt_target
        return self._circle(s, self.centre), v, self.alt_target

    @property
    def client_velocity(self) -> bool:
        """Flying a client's heading/speed or velocity setpoint (GUIDED_CHANGE_HEADING/SPEED,
        or a velocity-only SET_POSITION_TARGET_*) — what ``sitl/response.py`` shapes."""
        m = self.mode
        if self.sp is not None and (m is Mode.OFFBOARD or (m is Mode.GUIDED and not self.profile.is_px4)):
            return self.sp.pos is None
        return m is Mode.GUIDED and self.heading_hold is not None and not self.profile.is_px4

    def _circle(self, s: np.ndarray, c: tuple[float, float], cw: bool = True) -> float:
        dx, dy = s[S_X] - c[0], s[S_Y] - c[1]
        d = math.sqrt(dx * dx + dy * dy)
        if d < 1e-9:
            return float(s[S_PSI])
        r = self.loiter_r_units(s)
        th = math.atan2(dy, dx)
        a = math.atan(2.0 * (d - r) / r)
        return th - 0.5 * math.pi - a if cw else th + 0.5 * math.pi + a

    def _offboard(self, s: np.ndarray, v: float) -> tuple[float, float, float]:
        sp = self.sp
        if sp.pos is not None:
            x, y, alt = sp.pos
            if alt is not None:
                self.alt_target = alt
            spd = v
            if sp.vel is not None:
                spd = math.hypot(sp.vel[0], sp.vel[1]) / self.mpu or v
            dx, dy = x - s[S_X], y - s[S_Y]
            if math.hypot(dx, dy) < self.loiter_r_units(s):
                return self._circle(s, (x, y)), spd, self.alt_target
            return math.atan2(dy, dx), spd, self.alt_target
        vn, ve, vd = sp.vel
        sp_h = math.hypot(vn, ve)
        psi = math.atan2(vn, ve) if sp_h > 1e-3 else float(s[S_PSI])
        if vd != 0.0:
            self.alt_target = float(s[S_ALT]) - vd * self.tick_dt
        return psi, sp_h / self.mpu, self.alt_target

    def _auto(self, s: np.ndarray, t: float, geo, v: float) -> tuple[float, float, float]:
        items = self._mission()
        last = None
        while self.current < len(items):
            it = items[self.current]
            c = it.command
            if c == DO_CHANGE_SPEED:
                if it.param2 > 0:
                    self.speed_override = it.param2
                self._advance()
                continue
            if c not in MISSION_CMDS or (self.current == 0 and not self.profile.is_px4):
                self._advance()
                continue
            if c == NAV_RTL:
                self._advance()
                self.set_mode(Mode.RTL, s, "mission")
                return self._circle(s, self.centre), v, self.alt_target
            if c == NAV_TAKEOFF:
                alt = self.item_alt(it, s) or self.params.get("takeoff_alt")
                if s[S_ALT] >= alt - 0.5:
                    self._advance()
                    continue
                return float(s[S_PSI]), v, alt
            xy = self.item_xy(it, s, geo)
            alt = self.item_alt(it, s)
            self.alt_target = alt
            d = math.hypot(xy[0] - s[S_X], xy[1] - s[S_Y])
            if c == NAV_WAYPOINT:
                if d * self.mpu < self.params.get("wp_radius"):
                    self._advance()
                    continue
                return math.atan2(xy[1] - s[S_Y], xy[0] - s[S_X]), v, alt
            # loiters (and LAND: a plane without a runway circles the point)
            if c in (NAV_LOITER_TIME, NAV_LOITER_TURNS):
                r = self.loiter_r_units(s)
                if self.loiter_until is None and d < 1.5 * r:
                    dur = it.param1 if c == NAV_LOITER_TIME else it.param1 * 2 * math.pi * r / max(v, 1e-6)
                    self.loiter_until = t + dur
                if self.loiter_until is not None and t >= self.loiter_until:
                    self._advance()
                    continue
            return self._circle(s, xy), v, alt
        # past the end: a fixed wing circles the last position it was sent to
        for it in reversed(items):
            if it.command in (NAV_WAYPOINT, NAV_LOITER_UNLIM, NAV_LOITER_TIME, NAV_LOITER_TURNS, NAV_LAND) \
                    and (self.profile.is_px4 or it.seq > 0):
                last = it
                break
        if last is None:
            return self._circle(s, self.centre), v, self.alt_target
        return self._circle(s, self.item_xy(last, s, geo)), v, self.item_alt(last, s)

    def _advance(self) -> None:
        self.reached = self.current
        self.current += 1
        self.loiter_until = None
        self.mission_changed = True

    # -- slow checks (10 Hz sim) ------------------------------------------------------------
    def slow_update(self, s: np.ndarray, dt: float, wall: float) -> None:
        if self.armed:
            amps = self.params.get("sim_batt_amps") if self.flying else 0.5
            self.consumed_mah += amps * dt / 3.6
        if not (self.armed and self.flying):
            return
        # setpoint stream lost → LOITER (hold)
        guided = self.sp is not None or (self.mode is Mode.GUIDED and self.guided_cmd)
        if guided and self.mode in (Mode.OFFBOARD, Mode.GUIDED) and self.sp_wall \
                and wall - self.sp_wall[-1] > self.params.get("setpoint_timeout"):
            self.sp = None
            self.heading_hold = None
            self.guided_cmd = False
            self.say(SEV_CRITICAL, "Failsafe: setpoint timeout, LOITER")
            self.set_mode(Mode.LOITER, s, "failsafe")
        if self.gcs_last_wall is not None:  # only once a GCS has been seen, like the real ones
            self._gcs_failsafe(s, wall)
        # geofence → RTL
        if self.params.get("fence_enable") and self.params.get("fence_action"):
            what = self.fence.breach(float(s[S_X]), float(s[S_Y]))
            if what and not self.fence_fs:
                self.fence_fs = True
                self.say(SEV_CRITICAL, f"Fence breach: {what}, RTL")
                self.set_mode(Mode.RTL, s, "fence")
            elif not what:
                self.fence_fs = False
        # low battery → RTL
        if self.params.get("batt_fs_action") and not self.batt_fs and self.battery_low():
            self.batt_fs = True
            self.say(SEV_CRITICAL, "Failsafe: battery low, RTL")
            self.set_mode(Mode.RTL, s, "battery")

    def _gcs_failsafe(self, s: np.ndarray, wall: float) -> None:
        """GCS heartbeat lost for the timeout: ArduPlane (FS_GCS_ENABL, FS_LONG_ACTN) or
        PX4 (NAV_DLL_ACT ≠ 0: return)."""
        lost = wall - self.gcs_last_wall > self.params.get("fs_gcs_timeout")
        px4 = self.profile.is_px4
        if not lost or not self.params.get("fs_gcs_enable"):
            if self.gcs_fs:
                self.gcs_fs = False
                self.say(SEV_INFO, "Data link regained" if px4 else "GCS Failsafe Cleared")
            return
        if self.gcs_fs:
            return
        self.gcs_fs = True
        if px4:
            self.say(SEV_CRITICAL, "Connection to ground station lost, RTL")
            return self.set_mode(Mode.RTL, s, "failsafe")
        self.say(SEV_CRITICAL, "GCS Failsafe On: heartbeat lost")
        act = int(self.params.get("fs_long_action"))
        if self.mode is Mode.TAKEOFF or act == FS_LONG_PARACHUTE:  # ArduPlane: nothing (no chute)
            return
        if act == FS_LONG_GLIDE:
            return self.set_mode(Mode.FBWA, s, "failsafe")
        if act == FS_LONG_CONTINUE and self.mode in _APM_AUTO_MODES:
            return  # carry on with the mission / guided point / loiter
        self.set_mode(Mode.RTL, s, "failsafe")  # RTL, and Continue from a stick mode

    def battery_frac(self) -> float:
        cap = max(self.params.get("batt_capacity"), 1.0)
        return max(0.0, 1.0 - self.consumed_mah / cap)

    def battery_low(self) -> bool:
        if self.params.has_key("batt_low_mah"):
            low = self.params.get("batt_low_mah")
            return low > 0 and self.params.get("batt_capacity") - self.consumed_mah < low
        return self.battery_frac() < self.params.get("batt_low_frac")
