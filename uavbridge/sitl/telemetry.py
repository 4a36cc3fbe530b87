"""Telemetry streams: what each vehicle sends, how often, built from the fleet arrays.

Rates live in two integer arrays ``interval[N, S]`` and ``due[N, S]`` (ticks), so finding
the due messages of all vehicles is one numpy comparison per tick; only due messages
touch Python. Phases are staggered by vehicle index so N vehicles don't burst together.
"""

from __future__ import annotations

import math

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mav

from uavbridge.mavlink.extra_messages import MAVLINK_MSG_ID_PROTOCOL_VERSION
from uavbridge.mavlink.geo import psi_to_yaw
from uavbridge.sim.jit import jit
from uavbridge.sim.vehicle import G, S_ALT, S_PSI, S_V, S_W, S_X, S_Y

M = mav
# The one definition, compiled in. numba re-validates compute_derived's cache by this file
# only: after editing psi_to_yaw, touch this file (or clear the cache).
_psi_to_yaw = jit(inline="always")(psi_to_yaw)
HEARTBEAT, SYS_STATUS = M.MAVLINK_MSG_ID_HEARTBEAT, M.MAVLINK_MSG_ID_SYS_STATUS
SYSTEM_TIME, GPS_RAW_INT = M.MAVLINK_MSG_ID_SYSTEM_TIME, M.MAVLINK_MSG_ID_GPS_RAW_INT
ATTITUDE, LOCAL_POSITION_NED = M.MAVLINK_MSG_ID_ATTITUDE, M.MAVLINK_MSG_ID_LOCAL_POSITION_NED
GLOBAL_POSITION_INT, MISSION_CURRENT = M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, M.MAVLINK_MSG_ID_MISSION_CURRENT
VFR_HUD, BATTERY_STATUS = M.MAVLINK_MSG_ID_VFR_HUD, M.MAVLINK_MSG_ID_BATTERY_STATUS
HOME_POSITION, EXTENDED_SYS_STATE = M.MAVLINK_MSG_ID_HOME_POSITION, M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE
AUTOPILOT_VERSION = M.MAVLINK_MSG_ID_AUTOPILOT_VERSION
PROTOCOL_VERSION = MAVLINK_MSG_ID_PROTOCOL_VERSION  # common.xml; not in this pymavlink dialect

STREAMS = [HEARTBEAT, SYS_STATUS, SYSTEM_TIME, GPS_RAW_INT, ATTITUDE, LOCAL_POSITION_NED,
           GLOBAL_POSITION_INT, MISSION_CURRENT, VFR_HUD, BATTERY_STATUS, HOME_POSITION,
           EXTENDED_SYS_STATE]
COL = {m: k for k, m in enumerate(STREAMS)}
ONE_SHOT = {AUTOPILOT_VERSION, PROTOCOL_VERSION}  # REQUEST_MESSAGE only


def default_rates(position_hz: float) -> dict[int, float]:
    return {HEARTBEAT: 1.0, SYS_STATUS: 1.0, SYSTEM_TIME: 1.0, GPS_RAW_INT: 2.0,
            ATTITUDE: position_hz, GLOBAL_POSITION_INT: position_hz, LOCAL_POSITION_NED: 2.0,
            MISSION_CURRENT: 1.0, VFR_HUD: 2.0, BATTERY_STATUS: 1.0, HOME_POSITION: 0.5,
            EXTENDED_SYS_STATE: 1.0}


# REQUEST_DATA_STREAM groups, as ArduPilot maps them.
DATA_STREAMS = {
    M.MAV_DATA_STREAM_EXTENDED_STATUS: [SYS_STATUS, GPS_RAW_INT, MISSION_CURRENT],
    M.MAV_DATA_STREAM_POSITION: [GLOBAL_POSITION_INT, LOCAL_POSITION_NED],
    M.MAV_DATA_STREAM_EXTRA1: [ATTITUDE],
    M.MAV_DATA_STREAM_EXTRA2: [VFR_HUD],
    M.MAV_DATA_STREAM_EXTRA3: [BATTERY_STATUS, SYSTEM_TIME, EXTENDED_SYS_STATE],
}
DATA_STREAMS[M.MAV_DATA_STREAM_ALL] = sorted({m for v in DATA_STREAMS.values() for m in v})

_S = M
SENSORS = (_S.MAV_SYS_STATUS_SENSOR_3D_GYRO | _S.MAV_SYS_STATUS_SENSOR_3D_ACCEL
           | _S.MAV_SYS_STATUS_SENSOR_3D_MAG | _S.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
           | _S.MAV_SYS_STATUS_SENSOR_DIFFERENTIAL_PRESSURE | _S.MAV_SYS_STATUS_SENSOR_GPS
           | _S.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL | _S.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
           | _S.MAV_SYS_STATUS_SENSOR_YAW_POSITION | _S.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
           | _S.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL | _S.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
           | _S.MAV_SYS_STATUS_AHRS | _S.MAV_SYS_STATUS_SENSOR_BATTERY | _S.MAV_SYS_STATUS_GEOFENCE
           | _S.MAV_SYS_STATUS_PREARM_CHECK)

CAPABILITIES = (M.MAV_PROTOCOL_CAPABILITY_MISSION_INT | M.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
                | M.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
                | M.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
                | M.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
                | M.MAV_PROTOCOL_CAPABILITY_MAVLINK2 | M.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
                | M.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY)


class Scheduler:
    """Intervals and due times in (fractional) ticks: a stream due every 2.5 ticks goes out
    after 2 and 3 ticks alternately, so any rate up to the tick rate holds exactly on
    average (20 Hz at a 50 Hz tick is 20 Hz, not 25)."""

    def __init__(self, n: int, tick_hz: float, rates: dict[int, float]) -> None:
        self.tick_hz = tick_hz
        self.default = {m: self.interval_ticks(r) for m, r in rates.items()}
        self.interval = np.zeros((n, len(STREAMS)))
        for m, k in COL.items():
            self.interval[:, k] = self.default.get(m, 0.0)
        # the first telemetry goes out after tick 1 (sim time runs from 0)
        self.due = 1.0 + np.where(self.interval > 0, np.arange(n)[:, None] % np.maximum(self.interval, 1), 0.0)

    def ticks(self, rate_hz: float) -> int:
        """Hz → a whole interval in ticks for tick-counting callers; 0 = off."""
        if rate_hz <= 0:
            return 0
        return max(1, int(round(self.tick_hz / rate_hz)))

    def interval_ticks(self, rate_hz: float) -> float:
        """Hz → interval in ticks; 0 = off; faster than the tick rate runs every tick."""
        return 0.0 if rate_hz <= 0 else max(1.0, self.tick_hz / rate_hz)

    def set_interval_us(self, i: int, msgid: int, us: float, tick: int) -> bool:
        """SET_MESSAGE_INTERVAL semantics: -1 off, 0 default, else µs."""
        if msgid not in COL or not math.isfinite(us):
            return False
        k = COL[msgid]
        if us < 0:
            t = 0.0
        elif us == 0:
            t = self.default.get(msgid, 0.0)
        else:
            t = max(1.0, us * 1e-6 * self.tick_hz)
        self.interval[i, k] = t
        self.due[i, k] = tick + t
        return True

    def interval_us(self, i: int, msgid: int) -> int:
        """The interval in force (µs), -1 if off."""
        t = float(self.interval[i, COL[msgid]])
        return -1 if t == 0 else int(round(t * 1e6 / self.tick_hz))

    def pop_due(self, tick: int) -> tuple[np.ndarray, np.ndarray]:
        hit = (self.interval > 0) & (self.due <= tick)
        ii, kk = np.nonzero(hit)
        if len(ii):
            nxt = self.due[ii, kk] + self.interval[ii, kk]
            # accumulate (exact average); re-anchor a stream that fell behind (no burst)
            self.due[ii, kk] = np.where(nxt > tick, nxt, tick + self.interval[ii, kk])
        return ii, kk


# Columns of the derived-telemetry array (one row per vehicle, filled by one compiled call).
D_LAT, D_LON, D_ALT, D_YAW, D_HDG, D_V, D_VN, D_VE, D_CLIMB, D_ROLL, D_PITCH, D_YAWRATE, D_XN, D_YE = range(14)
D_DIM = 14


@jit
def compute_derived(st, prev_alt, dt, lat0, lon0, m_lat, m_lon, mpu, out):
    """Telemetry quantities of all vehicles for one tick (degrees, metres, radians)."""
    for i in range(st.shape[0]):
        psi = st[i, S_PSI]
        v = st[i, S_V] * mpu
        out[i, D_LAT] = lat0 + st[i, S_Y] * mpu / m_lat
        out[i, D_LON] = lon0 + st[i, S_X] * mpu / m_lon
        out[i, D_ALT] = st[i, S_ALT]
        yaw = _psi_to_yaw(psi)
        out[i, D_HDG] = yaw
        out[i, D_YAW] = yaw - 2.0 * math.pi if yaw > math.pi else yaw
        out[i, D_V] = v
        out[i, D_VN] = v * math.sin(psi)
        out[i, D_VE] = v * math.cos(psi)
        climb = (st[i, S_ALT] - prev_alt[i]) / dt
        out[i, D_CLIMB] = climb
        out[i, D_ROLL] = -math.atan2(v * st[i, S_W], G)  # a right (clockwise) turn banks right
        out[i, D_PITCH] = math.atan2(climb, max(v, 1e-3))
        out[i, D_YAWRATE] = -st[i, S_W]
        out[i, D_XN] = st[i, S_Y] * mpu
        out[i, D_YE] = st[i, S_X] * mpu


def heading_deg(yaw_rad: float) -> int:
    return int(round(math.degrees(yaw_rad))) % 360
