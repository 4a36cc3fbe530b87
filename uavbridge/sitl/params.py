"""The parameter table: real names per profile, typed, persistent for the process life.

Each entry has an internal key the autopilot code reads (``p.get("fs_gcs_timeout")``)
and the name a GCS sees (``FS_LONG_TIMEOUT`` on ArduPlane, ``COM_DL_LOSS_T`` on PX4).
Defaults that depend on the mission (airspeed limits) come from its ``uav`` limits.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass

from pymavlink.dialects.v20 import ardupilotmega as mav

REAL32 = mav.MAV_PARAM_TYPE_REAL32
INT32 = mav.MAV_PARAM_TYPE_INT32
INT8 = mav.MAV_PARAM_TYPE_INT8


@dataclass
class Param:
    name: str
    value: float
    type: int
    key: str | None = None  # internal key, None: shown and stored but not used


def _table(profile: str, vmin: float, vmax: float, cruise: float, loiter_r: float,
           wp_r: float, sysid: int) -> list[Param]:
    """(name, default, type, key) rows for one profile."""
    apm = [
        ("SYSID_THISMAV", sysid, INT32, "sysid"),
        ("SYSID_MYGCS", 255, INT32, None),
        ("AIRSPEED_MIN", vmin, REAL32, "airspeed_min"),
        ("AIRSPEED_MAX", vmax, REAL32, "airspeed_max"),
        ("AIRSPEED_CRUISE", cruise, REAL32, "airspeed_cruise"),
        ("WP_RADIUS", wp_r, REAL32, "wp_radius"),
        ("WP_LOITER_RAD", loiter_r, REAL32, "loiter_radius"),
        ("TKOFF_ALT", 30.0, REAL32, "takeoff_alt"),
        ("RTL_ALTITUDE", 60.0, REAL32, "rtl_alt"),
        ("ARMING_CHECK", 1, INT32, "arming_check"),
        ("FS_GCS_ENABL", 0, INT8, "fs_gcs_enable"),  # ArduPlane ships the GCS failsafe off
        ("FS_LONG_TIMEOUT", 5.0, REAL32, "fs_gcs_timeout"),
        ("FS_LONG_ACTN", 0, INT8, "fs_long_action"),  # 0 Continue, 1 RTL, 2 Glide, 3 Parachute
        ("GUID_TIMEOUT", 3.0, REAL32, "setpoint_timeout"),
        ("FENCE_ENABLE", 1, INT8, "fence_enable"),
        ("FENCE_ACTION", 1, INT8, "fence_action"),
        ("FENCE_TYPE", 6, INT8, None),
        ("BATT_CAPACITY", 5000, INT32, "batt_capacity"),
        ("BATT_LOW_MAH", 1000, INT32, "batt_low_mah"),
        ("BATT_FS_LOW_ACT", 1, INT8, "batt_fs_action"),
        ("BATT_LOW_VOLT", 10.5, REAL32, None),
        ("SIM_GPS_DISABLE", 0, INT8, "sim_gps_disable"),
        ("SIM_BATT_AMPS", 12.0, REAL32, "sim_batt_amps"),
        ("SR0_POSITION", 10, INT8, None),
        ("SR0_EXTRA1", 10, INT8, None),
    ]
    px4 = [
        ("MAV_SYS_ID", sysid, INT32, "sysid"),
        ("FW_AIRSPD_MIN", vmin, REAL32, "airspeed_min"),
        ("FW_AIRSPD_MAX", vmax, REAL32, "airspeed_max"),
        ("FW_AIRSPD_TRIM", cruise, REAL32, "airspeed_cruise"),
        ("NAV_ACC_RAD", wp_r, REAL32, "wp_radius"),
        ("NAV_LOITER_RAD", loiter_r, REAL32, "loiter_radius"),
        ("MIS_TAKEOFF_ALT", 30.0, REAL32, "takeoff_alt"),
        ("RTL_RETURN_ALT", 60.0, REAL32, "rtl_alt"),
        ("COM_ARM_CHK", 1, INT32, "arming_check"),
        ("NAV_DLL_ACT", 2, INT32, "fs_gcs_enable"),
        ("COM_DL_LOSS_T", 10.0, REAL32, "fs_gcs_timeout"),
        ("COM_OF_LOSS_T", 1.0, REAL32, "setpoint_timeout"),
        ("GF_ACTION", 3, INT32, "fence_action"),
        ("GF_ENABLE", 1, INT32, "fence_enable"),
        ("BAT1_CAPACITY", 5000.0, REAL32, "batt_capacity"),
        ("BAT_LOW_THR", 0.2, REAL32, "batt_low_frac"),
        ("COM_LOW_BAT_ACT", 3, INT32, "batt_fs_action"),
        ("SIM_GPS_DISABLE", 0, INT32, "sim_gps_disable"),
        ("SIM_BATT_AMPS", 12.0, REAL32, "sim_batt_amps"),
    ]
    rows = apm if profile == "ardupilot" else px4
    return [Param(n, float(v), t, k) for n, v, t, k in rows]


class ParamTable:
    """Name-ordered parameters of one vehicle."""

    def __init__(self, profile: str, sysid: int, vmin: float, vmax: float, loiter_r: float,
                 wp_r: float) -> None:
        cruise = round(0.5 * (vmin + vmax), 2)
        self._px4 = profile == "px4"
        self.params = sorted(_table(profile, round(vmin, 2), round(vmax, 2), cruise,
                                    round(loiter_r, 1), round(wp_r, 1), sysid),
                             key=lambda p: p.name)
        self._by_name = {p.name: p for p in self.params}
        self._by_key = {p.key: p for p in self.params if p.key}
        self.index = {p.name: i for i, p in enumerate(self.params)}

    def __len__(self) -> int:
        return len(self.params)

    def get(self, key: str) -> float:
        return self._by_key[key].value

    def has_key(self, key: str) -> bool:
        return key in self._by_key

    def set_key(self, key: str, value: float) -> None:
        self._by_key[key].value = float(value)

    def lookup(self, name: str) -> Param | None:
        return self._by_name.get(name)

    def set(self, name: str, wire_value: float, wire_type: int) -> Param | None:
        """PARAM_SET: store the decoded value; None if the name is unknown or not finite."""
        p = self._by_name.get(name)
        if p is None:
            return None
        v = self.decode(wire_value, wire_type if wire_type else p.type)
        if not math.isfinite(v):
            return None
        if p.type != REAL32:
            v = float(int(round(v)))
        p.value = v
        return p

    # PX4 sends integers bytewise (the int32 bits inside the float field); ArduPilot casts.
    def encode(self, p: Param) -> float:
        if p.type == REAL32:
            return p.value
        if self._px4:
            return struct.unpack("<f", struct.pack("<i", int(p.value)))[0]
        return float(p.value)

    def decode(self, wire: float, wire_type: int) -> float:
        if wire_type == REAL32 or not self._px4:
            return float(wire)
        return float(struct.unpack("<i", struct.pack("<f", wire))[0])
