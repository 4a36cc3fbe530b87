"""What QGroundControl's flight controls need: MISSION_START, change altitude, the
fixed-wing mode menu, system_status, the GCS failsafe as ArduPlane has it (pymavlink)."""

from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from sitl_client import arm_and_takeoff, mission_item, upload

A = mav
PX4_AUTO, PX4_HOLD, PX4_MISSION = 4, 3, 4


def _px4_mode(main: int, sub: int = 0) -> int:
    return (main << 16) | (sub << 24)


def _no_fence(gcs, profile="ardupilot"):
    if profile == "px4":
        gcs.set_param(0, "GF_ACTION", 0, A.MAV_PARAM_TYPE_INT32)
    else:
        gcs.set_param(0, "FENCE_ENABLE", 0, A.MAV_PARAM_TYPE_INT8)


# -- MAV_CMD_MISSION_START -------------------------------------------------------------------
def test_ardupilot_mission_start_switches_to_auto(sitl_factory):
    sitl, gcs = sitl_factory(n=1, speedup=10.0)
    arm_and_takeoff(gcs, 0, 30)
    assert gcs.command(0, A.MAV_CMD_MISSION_START, 0, 0) == A.MAV_RESULT_ACCEPTED
    gcs.wait("HEARTBEAT", 1, lambda m: m.custom_mode == A.PLANE_MODE_AUTO)


def test_px4_mission_start_denied_without_a_mission_then_flies_it(sitl_factory):
    sitl, gcs = sitl_factory(n=1, profile="px4", speedup=10.0)
    _no_fence(gcs, "px4")
    arm_and_takeoff(gcs, 0, 30)
    assert gcs.command(0, A.MAV_CMD_MISSION_START, 0, 0) == A.MAV_RESULT_DENIED
    lat, lon = sitl.geo.to_latlon(0.2, 0.2)
    assert upload(gcs, [mission_item(0, A.MAV_CMD_NAV_WAYPOINT, lat, lon, 40)]) == A.MAV_MISSION_ACCEPTED
    assert gcs.command(0, A.MAV_CMD_MISSION_START, 0, 0) == A.MAV_RESULT_ACCEPTED
    gcs.wait("HEARTBEAT", 1, lambda m: m.custom_mode == _px4_mode(PX4_AUTO, PX4_MISSION))


# -- change altitude -------------------------------------------------------------------------
def test_ardupilot_one_shot_local_offset_changes_altitude_and_stays_guided(sitl_factory):
    sitl, gcs = sitl_factory(n=1, speedup=10.0)
    _no_fence(gcs)
    arm_and_takeoff(gcs, 0, 30)
    assert gcs.command(0, A.MAV_CMD_DO_SET_MODE, 1, A.PLANE_MODE_GUIDED) == A.MAV_RESULT_ACCEPTED
    # QGC's "change altitude" on ArduPilot: one LOCAL_OFFSET_NED frame, x/y/z valid, z = -Δalt
    gcs.send(0, A.MAVLink_set_position_target_local_ned_message(
        0, 1, 1, A.MAV_FRAME_LOCAL_OFFSET_NED, 0xFFF8, 0, 0, -20.0, 0, 0, 0, 0, 0, 0, 0, 0))
    gcs.wait("GLOBAL_POSITION_INT", 1, lambda m: abs(m.relative_alt - 50000) < 1500, timeout=10)
    msgs = gcs.collect(4.0)  # past GUID_TIMEOUT (3 s wall)
    assert not [m for m in msgs if m.get_type() == "STATUSTEXT" and "timeout" in m.text]
    hb = [m for m in msgs if m.get_type() == "HEARTBEAT" and m.get_srcSystem() == 1]
    assert hb and all(m.custom_mode == A.PLANE_MODE_GUIDED for m in hb)


def test_px4_reposition_with_nan_latlon_means_here(sitl_factory):
    sitl, gcs = sitl_factory(n=1, profile="px4", speedup=10.0)
    _no_fence(gcs, "px4")
    arm_and_takeoff(gcs, 0, 30)
    nan, amsl = float("nan"), sitl.geo.alt0 + 55
    flag = A.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE
    # QGC's change altitude: NaN lat/lon, AMSL altitude
    assert gcs.command(0, A.MAV_CMD_DO_REPOSITION, -1, flag, 0, nan, nan, nan, amsl) == A.MAV_RESULT_ACCEPTED
    gcs.wait("HEARTBEAT", 1, lambda m: m.custom_mode == _px4_mode(PX4_AUTO, PX4_HOLD))
    gcs.wait("GLOBAL_POSITION_INT", 1, lambda m: abs(m.relative_alt - 55000) < 1500, timeout=15)
    # QGC's pause: everything NaN — hold here
    here = gcs.wait("GLOBAL_POSITION_INT", 1)
    assert gcs.command(0, A.MAV_CMD_DO_REPOSITION, -1, flag, 0, nan, nan, nan, nan) == A.MAV_RESULT_ACCEPTED
    x0, y0 = sitl.geo.from_latlon(here.lat * 1e-7, here.lon * 1e-7)
    assert math.hypot(sitl.aps[0].centre[0] - x0, sitl.aps[0].centre[1] - y0) * sitl.mpu < 100


# -- the fixed-wing mode menu ----------------------------------------------------------------
APM_MENU = [A.PLANE_MODE_CIRCLE, A.PLANE_MODE_STABILIZE, A.PLANE_MODE_TRAINING, A.PLANE_MODE_ACRO,
            A.PLANE_MODE_FLY_BY_WIRE_A, A.PLANE_MODE_FLY_BY_WIRE_B, A.PLANE_MODE_CRUISE,
            A.PLANE_MODE_AUTOTUNE]


def test_ardupilot_mode_menu_accepted_and_reported(sitl_factory):
    sitl, gcs = sitl_factory(n=1, speedup=10.0)
    _no_fence(gcs)
    arm_and_takeoff(gcs, 0, 30)
    for number in APM_MENU:
        assert gcs.command(0, A.MAV_CMD_DO_SET_MODE, 1, number) == A.MAV_RESULT_ACCEPTED, number
        gcs.wait("HEARTBEAT", 1, lambda m, k=number: m.custom_mode == k)
    # FBWA with no stick: wings level, heading and altitude held
    assert gcs.command(0, A.MAV_CMD_DO_SET_MODE, 1, A.PLANE_MODE_FLY_BY_WIRE_A) == A.MAV_RESULT_ACCEPTED
    gcs.collect(0.3)
    a = gcs.wait("GLOBAL_POSITION_INT", 1)
    b = gcs.wait("GLOBAL_POSITION_INT", 1, lambda m: m.time_boot_ms > a.time_boot_ms + 5000, timeout=5)
    assert abs((b.hdg - a.hdg + 18000) % 36000 - 18000) < 200 and abs(b.relative_alt - a.relative_alt) < 2000
    # CIRCLE: circles about where it was
    x0, y0 = sitl.geo.from_latlon(b.lat * 1e-7, b.lon * 1e-7)
    assert gcs.command(0, A.MAV_CMD_DO_SET_MODE, 1, A.PLANE_MODE_CIRCLE) == A.MAV_RESULT_ACCEPTED
    r_max, t_end = 0.0, b.time_boot_ms + 60000
    while True:
        m = gcs.wait("GLOBAL_POSITION_INT", 1, timeout=10)
        x, y = sitl.geo.from_latlon(m.lat * 1e-7, m.lon * 1e-7)
        r_max = max(r_max, math.hypot(x - x0, y - y0) * sitl.mpu)
        if m.time_boot_ms > t_end:
            break
    assert r_max < 4 * sitl.aps[0].params.get("loiter_radius")


@pytest.mark.parametrize("main", [7, 5, 2, 3])  # Stabilized, Acro, Altitude, Position
def test_px4_manual_main_modes_accepted_and_reported(sitl_factory, main):
    sitl, gcs = sitl_factory(n=1, profile="px4", speedup=10.0)
    _no_fence(gcs, "px4")
    arm_and_takeoff(gcs, 0, 30)
    assert gcs.command(0, A.MAV_CMD_DO_SET_MODE, 1, main, 0) == A.MAV_RESULT_ACCEPTED
    gcs.wait("HEARTBEAT", 1, lambda m: m.custom_mode == _px4_mode(main))


# -- system_status ---------------------------------------------------------------------------
def test_ardupilot_armed_on_the_ground_is_standby_until_flying(sitl_factory):
    sitl, gcs = sitl_factory(n=1, speedup=10.0)
    assert gcs.command(0, A.MAV_CMD_COMPONENT_ARM_DISARM, 1) == A.MAV_RESULT_ACCEPTED
    hb = gcs.wait("HEARTBEAT", 1, lambda m: m.base_mode & A.MAV_MODE_FLAG_SAFETY_ARMED)
    assert hb.system_status == A.MAV_STATE_STANDBY
    assert gcs.command(0, A.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 30) == A.MAV_RESULT_ACCEPTED
    gcs.wait("HEARTBEAT", 1, lambda m: m.system_status == A.MAV_STATE_ACTIVE)


# -- GCS failsafe (ArduPlane: FS_GCS_ENABL, FS_LONG_ACTN, FS_LONG_TIMEOUT) -------------------
HB = A.MAVLink_heartbeat_message(A.MAV_TYPE_GCS, A.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3)


def _param(gcs, name):
    gcs.send(0, A.MAVLink_param_request_read_message(1, 1, name.encode(), -1))
    return gcs.wait("PARAM_VALUE", 1, lambda m: m.param_id == name).param_value


def _texts(msgs):
    return [m.text for m in msgs if m.get_type() == "STATUSTEXT"]


def test_ardupilot_gcs_failsafe_off_by_default(sitl_factory):
    sitl, gcs = sitl_factory(n=1, speedup=10.0)
    assert _param(gcs, "FS_GCS_ENABL") == 0 and _param(gcs, "FS_LONG_ACTN") == 0
    _no_fence(gcs)
    gcs.set_param(0, "FS_LONG_TIMEOUT", 1.0)
    gcs.send(0, HB)
    arm_and_takeoff(gcs, 0, 30)
    msgs = gcs.collect(2.5)  # heartbeat silent > FS_LONG_TIMEOUT
    assert not [t for t in _texts(msgs) if "Failsafe" in t]
    assert sitl.aps[0].mode.value == "LOITER"


def test_ardupilot_gcs_failsafe_continue_then_cleared_then_rtl_from_fbwa(sitl_factory):
    sitl, gcs = sitl_factory(n=1, speedup=10.0)
    _no_fence(gcs)
    gcs.set_param(0, "FS_GCS_ENABL", 1, A.MAV_PARAM_TYPE_INT8)
    gcs.set_param(0, "FS_LONG_TIMEOUT", 1.0)
    gcs.send(0, HB)
    arm_and_takeoff(gcs, 0, 30)
    gcs.send(0, HB)
    # FS_LONG_ACTN 0 (Continue): in an auto mode (LOITER) it carries on
    on = gcs.wait("STATUSTEXT", 1, lambda m: m.text.startswith("GCS Failsafe On"), timeout=5)
    assert "heartbeat" in on.text.lower()
    gcs.collect(0.5)
    assert sitl.aps[0].mode.value == "LOITER"
    gcs.send(0, HB)
    gcs.wait("STATUSTEXT", 1, lambda m: m.text.startswith("GCS Failsafe Cleared"), timeout=5)
    # in a manual-like mode (FBWA) Continue means RTL, as ArduPlane does
    assert gcs.command(0, A.MAV_CMD_DO_SET_MODE, 1, A.PLANE_MODE_FLY_BY_WIRE_A) == A.MAV_RESULT_ACCEPTED
    gcs.wait("STATUSTEXT", 1, lambda m: m.text.startswith("GCS Failsafe On"), timeout=5)
    gcs.wait("HEARTBEAT", 1, lambda m: m.custom_mode == A.PLANE_MODE_RTL)

