"""Outbound messages of a vehicle (and of the target tracker), built from the fleet state.

The derived telemetry of all vehicles is computed once per tick by one compiled call;
GLOBAL_POSITION_INT and ATTITUDE take the cached fast framing path on unsigned links.
"""

from __future__ import annotations

import math

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mav

from uavbridge.sim.vehicle import S_PSI, S_V, S_X, S_Y
from uavbridge.sitl import telemetry as tm
from uavbridge.sitl.autopilot import Autopilot
from uavbridge.mavlink.codec import FastFrame, pack
from uavbridge.mavlink.extra_messages import MAVLink_protocol_version_message
from uavbridge.mavlink.geo import psi_to_yaw
from uavbridge.mavlink.modes import Mode

M = mav
_SW_VERSION = {"ardupilot": (4 << 24) | (5 << 16) | (0 << 8) | 255,
               "px4": (1 << 24) | (15 << 16) | (0 << 8) | 255}


class Messages:
    def __init__(self, sitl) -> None:
        self.s = sitl

    def _d(self) -> np.ndarray:
        """Derived telemetry of all vehicles, computed once per tick on first use."""
        s = self.s
        if s._dtick != s.clock.tick:
            s._dtick = s.clock.tick
            g = s.geo
            tm.compute_derived(s.phys.af_sensed, g.lat0, g.lon0, g.m_per_deg_lat,
                               g.m_per_deg_lon, s.mpu, s.D)
        return s.D

    def _row(self, i: int) -> list[float]:
        return self._d()[i].tolist()

    def fast_frame(self, ff: FastFrame, msgid: int, i: int) -> bytes:
        s = self.s
        r = self._d()[i].tolist()
        c = s.codecs[i]
        tb = s.clock.time_boot_ms
        if msgid == tm.GLOBAL_POSITION_INT:
            return ff.frame(c, tb, int(round(r[tm.D_LAT] * 1e7)), int(round(r[tm.D_LON] * 1e7)),
                            int((s.geo.alt0 + r[tm.D_ALT]) * 1000), int(r[tm.D_ALT] * 1000),
                            int(r[tm.D_VN] * 100), int(r[tm.D_VE] * 100), int(-r[tm.D_CLIMB] * 100),
                            int(round(math.degrees(r[tm.D_HDG]) * 100)) % 36000)
        return ff.frame(c, tb, r[tm.D_ROLL], r[tm.D_PITCH], r[tm.D_YAW], 0.0, 0.0, r[tm.D_YAWRATE])

    def build(self, msgid: int, i: int):
        """The message ``msgid`` of vehicle ``i`` now."""
        s = self.s
        ap = s.aps[i]
        tb = s.clock.time_boot_ms
        D = tm
        if msgid == tm.GLOBAL_POSITION_INT:
            r = self._row(i)
            return M.MAVLink_global_position_int_message(
                tb, int(round(r[D.D_LAT] * 1e7)), int(round(r[D.D_LON] * 1e7)), int((s.geo.alt0 + r[D.D_ALT]) * 1000),
                int(r[D.D_ALT] * 1000), int(r[D.D_VN] * 100), int(r[D.D_VE] * 100), int(-r[D.D_CLIMB] * 100),
                int((round(math.degrees(r[D.D_HDG]) * 100) % 36000)))
        if msgid == tm.ATTITUDE:
            r = self._row(i)
            return M.MAVLink_attitude_message(tb, float(r[D.D_ROLL]), float(r[D.D_PITCH]), float(r[D.D_YAW]),
                                              0.0, 0.0, float(r[D.D_YAWRATE]))
        if msgid == tm.HEARTBEAT:
            fs = ap.gcs_fs or ap.fence_fs or ap.batt_fs
            # ArduPlane is ACTIVE only when flying (QGC reads armed + ACTIVE as airborne);
            # PX4 whenever armed
            active = ap.armed and (ap.flying or s.profile.is_px4)
            status = (M.MAV_STATE_EMERGENCY if ap.crashed else
                      M.MAV_STATE_CRITICAL if fs and ap.armed else
                      M.MAV_STATE_ACTIVE if active else M.MAV_STATE_STANDBY)
            return M.MAVLink_heartbeat_message(M.MAV_TYPE_FIXED_WING, s.profile.autopilot,
                                               s.profile.base_mode(ap.mode, ap.armed),
                                               s.profile.custom_mode(ap.mode), status, 3)
        if msgid == tm.SYS_STATUS:
            health = tm.SENSORS
            if not ap.healthy:
                health &= ~(M.MAV_SYS_STATUS_SENSOR_GPS | M.MAV_SYS_STATUS_PREARM_CHECK)
            if ap.fence_fs:
                health &= ~M.MAV_SYS_STATUS_GEOFENCE
            frac = ap.battery_frac()
            return M.MAVLink_sys_status_message(
                tm.SENSORS, tm.SENSORS, health, 150, int(self._volts(frac) * 1000),
                int(self._amps(ap) * 100), int(frac * 100), 0, 0, 0, 0, 0, 0)
        if msgid == tm.GPS_RAW_INT:
            r = self._row(i)
            fix = 0 if not ap.healthy else 3
            return M.MAVLink_gps_raw_int_message(
                int(s.clock.sim_time * 1e6), fix, int(round(r[D.D_LAT] * 1e7)), int(round(r[D.D_LON] * 1e7)),
                int((s.geo.alt0 + r[D.D_ALT]) * 1000), 121, 200, int(r[D.D_GS] * 100),
                int((round(math.degrees(r[D.D_COG]) * 100) % 36000)), 12 if fix else 0)
        if msgid == tm.LOCAL_POSITION_NED:
            r = self._row(i)
            return M.MAVLink_local_position_ned_message(tb, float(r[D.D_XN]), float(r[D.D_YE]), float(-r[D.D_ALT]),
                                                        float(r[D.D_VN]), float(r[D.D_VE]), float(-r[D.D_CLIMB]))
        if msgid == tm.VFR_HUD:
            r = self._row(i)
            thr = 0 if not ap.flying else int(40 + 50 * (r[D.D_V] - ap.params.get("airspeed_min")) /
                                               max(ap.params.get("airspeed_max") - ap.params.get("airspeed_min"), 1e-3))
            return M.MAVLink_vfr_hud_message(float(r[D.D_V]), float(r[D.D_GS]), int((round(math.degrees(r[D.D_HDG]) * 100) % 36000) // 100),
                                             max(0, min(100, thr)), float(s.geo.alt0 + r[D.D_ALT]),
                                             float(r[D.D_CLIMB]))
        if msgid == tm.WIND:  # ArduPilot: where the wind comes from, deg; speed m/s
            wn, we = s.phys.estimated_wind_ne(i)
            frm = math.degrees(math.atan2(-we, -wn)) % 360.0
            return M.MAVLink_wind_message(frm, math.hypot(wn, we), 0.0)
        if msgid == tm.WIND_COV:  # PX4: the wind velocity, NED m/s
            wn, we = s.phys.estimated_wind_ne(i)
            return M.MAVLink_wind_cov_message(int(s.clock.sim_time * 1e6), wn, we, 0.0, 0.0, 0.0,
                                              float(s.geo.alt0 + self._row(i)[D.D_ALT]), 0.0, 0.0)
        if msgid == tm.SYSTEM_TIME:
            return M.MAVLink_system_time_message(int((s.unix0 + s.clock.sim_time) * 1e6), tb)
        if msgid == tm.MISSION_CURRENT:
            total = len(s.missions[i].stored(0))
            state = (M.MISSION_STATE_NO_MISSION if not ap.has_nav else
                     M.MISSION_STATE_ACTIVE if ap.mode is Mode.AUTO else M.MISSION_STATE_PAUSED)
            return M.MAVLink_mission_current_message(ap.current, total, state, 0)
        if msgid == tm.BATTERY_STATUS:
            frac = ap.battery_frac()
            volts = [int(self._volts(frac) * 1000)] + [65535] * 9
            return M.MAVLink_battery_status_message(0, M.MAV_BATTERY_FUNCTION_ALL, M.MAV_BATTERY_TYPE_LIPO,
                                                    32767, volts, int(self._amps(ap) * 100),
                                                    int(ap.consumed_mah), -1, int(frac * 100), 0,
                                                    M.MAV_BATTERY_CHARGE_STATE_OK if frac > 0.2 else
                                                    M.MAV_BATTERY_CHARGE_STATE_LOW, [0] * 4, 0, 0)
        if msgid == tm.EXTENDED_SYS_STATE:
            landed = (M.MAV_LANDED_STATE_ON_GROUND if not ap.flying else
                      M.MAV_LANDED_STATE_TAKEOFF if ap.mode is Mode.TAKEOFF else M.MAV_LANDED_STATE_IN_AIR)
            return M.MAVLink_extended_sys_state_message(M.MAV_VTOL_STATE_UNDEFINED, landed)
        if msgid == tm.HOME_POSITION:
            x, y, alt = ap.home
            lat, lon = s.geo.to_latlon(x, y)
            return M.MAVLink_home_position_message(
                int(round(lat * 1e7)), int(round(lon * 1e7)), int((s.geo.alt0 + alt) * 1000),
                y * s.mpu, x * s.mpu, -alt, [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0,
                int(s.clock.sim_time * 1e6))
        if msgid == tm.AUTOPILOT_VERSION:
            cap = tm.CAPABILITIES | (M.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE if s.profile.is_px4
                                     else M.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST)
            return M.MAVLink_autopilot_version_message(cap, _SW_VERSION[s.profile.name], 0, 0, 0,
                                                       [0] * 8, [0] * 8, [0] * 8, 0, 0, 0x5500 + i + 1,
                                                       [0] * 18)
        if msgid == tm.PROTOCOL_VERSION:
            return MAVLink_protocol_version_message(200, 100, 200)
        raise KeyError(msgid)

    @staticmethod
    def _amps(ap: Autopilot) -> float:
        return 0.0 if not ap.armed else (ap.params.get("sim_batt_amps") if ap.flying else 0.5)

    @staticmethod
    def _volts(frac: float) -> float:
        return 10.5 + 2.1 * frac  # 3S LiPo, empty → full

    def send_targets(self, tick: int) -> None:
        """Targets as a tracker feed: ADSB_VEHICLE from the tracker system, plus its heartbeat."""
        s = self.s
        tr, codec = s.tracker, s.codecs[-1]
        if tr is None:
            return
        if tick % s.sched.ticks(1.0) < s._target_every:
            tr.broadcast(M.MAVLink_heartbeat_message(M.MAV_TYPE_ADSB, M.MAV_AUTOPILOT_INVALID, 0, 0,
                                                     M.MAV_STATE_ACTIVE, 3).pack(codec))
            codec.seq = (codec.seq + 1) & 0xFF
        tgt = s.world.tgt
        lat, lon = s.geo.to_latlon(tgt[:, S_X], tgt[:, S_Y])
        flags = (M.ADSB_FLAGS_VALID_COORDS | M.ADSB_FLAGS_VALID_ALTITUDE | M.ADSB_FLAGS_VALID_HEADING
                 | M.ADSB_FLAGS_VALID_VELOCITY | M.ADSB_FLAGS_VALID_CALLSIGN)
        for j in range(tgt.shape[0]):
            yaw = psi_to_yaw(tgt[j, S_PSI])
            msg = M.MAVLink_adsb_vehicle_message(
                0xAB0000 + j, int(round(lat[j] * 1e7)), int(round(lon[j] * 1e7)),
                M.ADSB_ALTITUDE_TYPE_GEOMETRIC, int(s.geo.alt0 * 1000),
                int(round(math.degrees(yaw) * 100)) % 36000, int(tgt[j, S_V] * s.mpu * 100), 0,
                f"TGT{j}".encode(), M.ADSB_EMITTER_TYPE_SERVICE_SURFACE, 0, flags, 0)
            tr.broadcast(pack(codec, msg))
