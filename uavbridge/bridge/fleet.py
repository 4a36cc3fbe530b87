"""Telemetry → the state of every vehicle and target, each with its age.

Positions come from GLOBAL_POSITION_INT (lat/lon → env units about the mission origin,
heading, velocity NED), stamped with the vehicle clock (``time_boot_ms``). Targets come
from the tracker's ADSB_VEHICLE traffic, stamped with the fleet clock at receipt less the
report's ``tslc`` (ADSB carries no time). The fleet clock is the newest vehicle time seen.

:meth:`Fleet.fill` writes a world at one vehicle time ``t``: each vehicle is carried from
its latest sample to ``t`` along its velocity (samples of N vehicles are staggered over a
few ticks; the correction is millimetres) and its heading along ATTITUDE's yaw rate (a
vehicle turning 40°/s reads 4° stale after 0.1 s; the env's decision reads the AHRS at its
instant), each target from its report along its heading and
speed (a tracker feed is slower — 2 Hz from the SITL, 1–2 Hz from an ADS-B receiver — so a
report is up to half a second old, a target turning 45°/s meets the decision a fifth of a
radian off, and the env's decision sees its targets as they are), and any entity whose data is older than
``MAX_AGE_S`` — or a vehicle silent on the wall clock for more than ``lost_after_s`` — is
absent (``ok = False``), which ``build_obs`` turns into ``present = 0``. Nothing stale is
reused silently: :attr:`age` of every field is available and logged.
"""

from __future__ import annotations

import math
import time

import numpy as np

from pymavlink.dialects.v20 import ardupilotmega as mav

from uavbridge.mavlink.geo import Geo, yaw_to_psi
from uavbridge.sim.shield import KN_PHI, KN_PSI_SP, KN_V_SP, KN_VAIR, KN_VX, KN_VY, KN_WE, KN_WN
from uavbridge.sim.wind_triangle import wind_estimate
from uavbridge.sim.obs_spec import MAX_AGE_S
from uavbridge.sim.vehicle import S_ALT, S_PSI, S_V, S_W, S_X, S_Y, wrap_angle

HEARTBEAT, SYS_STATUS, GLOBAL_POSITION_INT, ADSB_VEHICLE = 0, 1, 33, 246
ATTITUDE, VFR_HUD = mav.MAVLINK_MSG_ID_ATTITUDE, mav.MAVLINK_MSG_ID_VFR_HUD
WIND, WIND_COV = mav.MAVLINK_MSG_ID_WIND, mav.MAVLINK_MSG_ID_WIND_COV
STATUSTEXT, COMMAND_ACK = 253, 77
MESSAGE_INTERVAL = mav.MAVLINK_MSG_ID_MESSAGE_INTERVAL
PREARM = 1 << 28  # MAV_SYS_STATUS_PREARM_CHECK


class Fleet:
    def __init__(self, n: int, n_targets: int, geo: Geo, lost_after_s: float = 2.0) -> None:
        self.n, self.T, self.geo = n, n_targets, geo
        self.lost_after_s = lost_after_s
        self.pos = np.zeros((n, 6))          # x, y, alt(m), psi, v (u/s), vn/ve unused
        self.vel = np.zeros((n, 2))          # vx, vy env units / s
        self.roll = np.zeros(n)              # ATTITUDE, rad (right wing down > 0)
        self.psi_rate = np.zeros(n)          # ATTITUDE's yaw rate as dψ/dt, rad/s (ψ counter-clockwise)
        self.airspeed = np.full(n, np.nan)   # VFR_HUD, u/s (NaN: not heard yet)
        self.wind = np.full((n, 2), np.nan)  # WIND / WIND_COV: east, north u/s (blowing toward)
        self.pos_t = np.full(n, -np.inf)     # vehicle time of the sample, s
        self.pos_wall = np.full(n, -np.inf)
        self.hb_wall = np.full(n, -np.inf)
        self.autopilot = np.full(n, -1)
        self.base_mode = np.zeros(n, np.int64)
        self.custom_mode = np.zeros(n, np.int64)
        self.health_ok = np.zeros(n, bool)
        self.health_seen = np.zeros(n, bool)
        self.lost = np.zeros(n, bool)
        self.clock = -np.inf                 # newest vehicle time seen, s
        self.icao: dict[int, int] = {}       # ADSB address → target slot
        self.tgt = np.zeros((n_targets, 5))  # x, y, psi, v, (unused)
        self.tgt_t = np.full(n_targets, -np.inf)
        self.extra_targets = 0
        self.reordered = 0
        self.texts: list[tuple[int, int, str]] = []
        self.acks: list[tuple[int, int, int]] = []
        self.ack_param2: dict[tuple[int, int], int] = {}  # (vehicle, command) → last result_param2
        self.intervals: dict[tuple[int, int], int] = {}  # (vehicle, message id) → µs (-1 off)

    # -- ingest ----------------------------------------------------------------------------
    def ingest(self, i: int, m, wall: float) -> None:
        t = m.get_msgId()
        if i < 0:
            if t == ADSB_VEHICLE:
                self._adsb(m)
            return
        if t == GLOBAL_POSITION_INT:
            tb = m.time_boot_ms * 1e-3
            if tb < self.pos_t[i]:  # reordered by the network: keep the newer sample
                self.reordered += 1
                return
            x, y = self.geo.from_latlon_e7(m.lat, m.lon)
            mpu = self.geo.mpu
            vn, ve = m.vx * 0.01, m.vy * 0.01
            p = self.pos[i]
            p[0], p[1], p[2] = x, y, m.relative_alt * 1e-3
            p[3] = yaw_to_psi(math.radians(m.hdg * 0.01)) if m.hdg != 65535 else math.atan2(vn, ve)
            p[4] = math.hypot(vn, ve) / mpu
            self.vel[i] = ve / mpu, vn / mpu
            self.pos_t[i] = tb
            self.pos_wall[i] = wall
            if tb > self.clock:
                self.clock = tb
        elif t == ATTITUDE:
            self.roll[i] = m.roll
            self.psi_rate[i] = -m.yawspeed if math.isfinite(m.yawspeed) else 0.0
        elif t == VFR_HUD:
            self.airspeed[i] = m.airspeed / self.geo.mpu
        elif t == WIND:  # ArduPilot: where it blows from, compass degrees; m/s
            d = math.radians(m.direction)
            self.wind[i] = (-m.speed * math.sin(d) / self.geo.mpu,
                            -m.speed * math.cos(d) / self.geo.mpu)
        elif t == WIND_COV:  # PX4: the wind's velocity, north and east m/s
            if math.isfinite(m.wind_x) and math.isfinite(m.wind_y):
                self.wind[i] = m.wind_y / self.geo.mpu, m.wind_x / self.geo.mpu
        elif t == HEARTBEAT:
            if m.type in (6, 27):  # GCS / ADSB: not a vehicle
                return
            self.hb_wall[i] = wall
            self.autopilot[i] = m.autopilot
            self.base_mode[i] = m.base_mode
            self.custom_mode[i] = m.custom_mode
        elif t == SYS_STATUS:
            need = m.onboard_control_sensors_enabled & PREARM
            self.health_seen[i] = True
            self.health_ok[i] = bool(m.onboard_control_sensors_health & PREARM) if need else True
        elif t == STATUSTEXT:
            self.texts.append((i, m.severity, m.text))
        elif t == MESSAGE_INTERVAL:
            self.intervals[(i, m.message_id)] = m.interval_us
        elif t == COMMAND_ACK:
            self.acks.append((i, m.command, m.result))
            self.ack_param2[(i, m.command)] = getattr(m, "result_param2", 0)

    def _adsb(self, m) -> None:
        if not (m.flags & 1):  # ADSB_FLAGS_VALID_COORDS
            return
        j = self.icao.get(m.ICAO_address)
        if j is None:
            if len(self.icao) >= self.T:
                self.extra_targets += 1
                return
            j = self.icao[m.ICAO_address] = len(self.icao)
        x, y = self.geo.from_latlon_e7(m.lat, m.lon)
        self.tgt[j, 0], self.tgt[j, 1] = x, y
        self.tgt[j, 2] = yaw_to_psi(math.radians(m.heading * 0.01))
        self.tgt[j, 3] = m.hor_velocity * 0.01 / self.geo.mpu
        self.tgt_t[j] = self.clock - m.tslc  # tslc: whole seconds since the tracker heard it

    # -- state -----------------------------------------------------------------------------
    def armed(self, i: int) -> bool:
        return bool(self.base_mode[i] & 128)

    def update_lost(self, wall: float | None = None) -> list[int]:
        """Mark vehicles silent > ``lost_after_s`` (wall) or older than MAX_AGE_S (vehicle
        clock) as lost; → indices newly lost."""
        wall = time.monotonic() if wall is None else wall
        age = self.clock - self.pos_t
        lost = ((wall - self.pos_wall) > self.lost_after_s) | (age > MAX_AGE_S)
        new = list(np.flatnonzero(lost & ~self.lost))
        self.lost = lost
        return new

    def ages(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        return t - self.pos_t, t - self.tgt_t

    def fill_kin(self, kin: np.ndarray, setpoints: np.ndarray) -> None:
        """The shield's view of each vehicle (``sim/shield.py`` ``KN_*``): ground velocity,
        airspeed (its groundspeed until VFR_HUD is heard), bank, the setpoint it flies
        now (``setpoints[n, ≥2]``, heading and speed as last sent), and the autopilot's wind
        estimate (until WIND / WIND_COV is heard: ground velocity − airspeed along the nose)."""
        for i in range(self.n):
            k = kin[i]
            k[KN_VX], k[KN_VY] = self.vel[i]
            a = self.airspeed[i]
            k[KN_VAIR] = a if math.isfinite(a) and a > 0.0 else self.pos[i, 4]
            k[KN_PHI] = self.roll[i]
            k[KN_PSI_SP], k[KN_V_SP] = setpoints[i, 0], setpoints[i, 1]
            if math.isfinite(self.wind[i, 0]):
                k[KN_WE], k[KN_WN] = self.wind[i]
            else:
                k[KN_WE], k[KN_WN] = wind_estimate(k[KN_VX], k[KN_VY], k[KN_VAIR], self.pos[i, 3])

    def fill(self, t: float, uav: np.ndarray, uav_ok: np.ndarray, tgt: np.ndarray,
             tgt_ok: np.ndarray) -> None:
        """Write the world at vehicle time ``t`` into env-layout arrays."""
        self.update_lost()
        ua, ta = self.ages(t)
        # a sample of this very instant (lockstep) is taken as reported, whatever the
        # vehicle clock's float rounding
        ua[np.abs(ua) < 1e-6] = 0.0
        ta[np.abs(ta) < 1e-6] = 0.0
        for i in range(self.n):
            ok = not self.lost[i] and ua[i] <= MAX_AGE_S
            uav_ok[i] = ok
            if not ok:
                uav[i] = 0.0
                continue
            p, dt = self.pos[i], ua[i]
            uav[i, S_X] = p[0] + self.vel[i, 0] * dt
            uav[i, S_Y] = p[1] + self.vel[i, 1] * dt
            uav[i, S_ALT] = p[2]
            uav[i, S_PSI] = wrap_angle(p[3] + self.psi_rate[i] * dt)
            uav[i, S_V] = p[4]
            uav[i, S_W] = 0.0
        for j in range(self.T):
            ok = ta[j] <= MAX_AGE_S
            tgt_ok[j] = ok
            if not ok:
                tgt[j] = 0.0
                continue
            g, dt = self.tgt[j], ta[j]
            tgt[j, S_X] = g[0] + g[3] * math.cos(g[2]) * dt
            tgt[j, S_Y] = g[1] + g[3] * math.sin(g[2]) * dt
            tgt[j, S_PSI], tgt[j, S_V] = g[2], g[3]
            tgt[j, S_ALT] = tgt[j, S_W] = 0.0
