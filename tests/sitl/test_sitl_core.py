"""Heartbeats, telemetry, params, commands, modes, guided/offboard control (pymavlink)."""

from __future__ import annotations

import math
import struct
import time

from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mav

from sitl_client import arm_and_takeoff

A = mav


def test_heartbeats_from_all_sysids_via_mavutil(sitl_factory):
    sitl, gcs = sitl_factory(n=4)
    gcs.close()  # use a real pymavlink connection on the GCS port instead
    conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{sitl.opt.gcs_port}", source_system=255)
    try:
        seen = {}
        end = time.monotonic() + 15
        while time.monotonic() < end and len(seen) < 4:
            m = conn.recv_match(type="HEARTBEAT", blocking=True, timeout=1)
            if m is not None and m.get_srcSystem() <= 4:  # 200 is the target tracker
                seen[m.get_srcSystem()] = m
        assert sorted(seen) == [1, 2, 3, 4]
        for m in seen.values():
            assert m.type == A.MAV_TYPE_FIXED_WING and m.autopilot == A.MAV_AUTOPILOT_ARDUPILOTMEGA
            assert m.base_mode & A.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
            assert not m.base_mode & A.MAV_MODE_FLAG_SAFETY_ARMED
    finally:
        conn.close()


def test_telemetry_rates_and_sim_clock(sitl_factory):
    sitl, gcs = sitl_factory(n=1, speedup=4.0)
    msgs = gcs.collect(1.0)
    gpi = [m for m in msgs if m.get_type() == "GLOBAL_POSITION_INT"]
    att = [m for m in msgs if m.get_type() == "ATTITUDE"]
    types = {m.get_type() for m in msgs}
    for t in ("SYS_STATUS", "GPS_RAW_INT", "VFR_HUD", "SYSTEM_TIME", "BATTERY_STATUS",
              "EXTENDED_SYS_STATE", "LOCAL_POSITION_NED", "HOME_POSITION"):
        assert t in types, t
    # 10 Hz of sim time: time_boot_ms steps by 100 ms
    steps = {b.time_boot_ms - a.time_boot_ms for a, b in zip(gpi, gpi[1:])}
    assert steps == {100}, steps
    assert len(att) >= 0.8 * len(gpi)
    span = (gpi[-1].time_boot_ms - gpi[0].time_boot_ms) / 1000
    assert 2.0 < span < 4.5  # ~4 s of sim time per wall second at speedup 4
    st = next(m for m in msgs if m.get_type() == "SYS_STATUS")
    assert st.onboard_control_sensors_health & A.MAV_SYS_STATUS_PREARM_CHECK


def test_message_interval_and_request_message(sitl_factory):
    sitl, gcs = sitl_factory(n=1, speedup=2.0)
    assert gcs.command(0, A.MAV_CMD_SET_MESSAGE_INTERVAL, 33, 500_000) == A.MAV_RESULT_ACCEPTED
    gcs.collect(0.2)
    gpi = [m for m in gcs.collect(1.5) if m.get_type() == "GLOBAL_POSITION_INT"]
    assert {b.time_boot_ms - a.time_boot_ms for a, b in zip(gpi, gpi[1:])} == {500}
    assert gcs.command(0, A.MAV_CMD_SET_MESSAGE_INTERVAL, 33, -1) == A.MAV_RESULT_ACCEPTED
    assert gcs.command(0, A.MAV_CMD_SET_MESSAGE_INTERVAL, 9999, 1000) == A.MAV_RESULT_DENIED
    assert gcs.command(0, A.MAV_CMD_REQUEST_MESSAGE, 148) == A.MAV_RESULT_ACCEPTED
    v = gcs.wait("AUTOPILOT_VERSION", 1)
    for cap in ("MISSION_INT", "COMMAND_INT", "PARAM_FLOAT", "SET_POSITION_TARGET_LOCAL_NED",
                "SET_POSITION_TARGET_GLOBAL_INT", "MAVLINK2", "MISSION_FENCE", "MISSION_RALLY"):
        assert v.capabilities & getattr(A, "MAV_PROTOCOL_CAPABILITY_" + cap), cap
    assert not v.capabilities & A.MAV_PROTOCOL_CAPABILITY_FTP
    assert gcs.command(0, A.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1) == A.MAV_RESULT_ACCEPTED
    gcs.wait("AUTOPILOT_VERSION", 1)
    assert gcs.command(0, A.MAV_CMD_GET_HOME_POSITION) == A.MAV_RESULT_ACCEPTED
    h = gcs.wait("HOME_POSITION", 1)
    assert abs(h.altitude - sitl.geo.alt0 * 1000) < 1000
    # legacy REQUEST_DATA_STREAM
    gcs.send(0, A.MAVLink_request_data_stream_message(1, 1, A.MAV_DATA_STREAM_EXTRA1, 2, 1))
    gcs.collect(0.3)
    att = [m for m in gcs.collect(1.5) if m.get_type() == "ATTITUDE"]
    assert {b.time_boot_ms - a.time_boot_ms for a, b in zip(att, att[1:])} == {500}


def test_params_list_read_set(sitl_factory):
    sitl, gcs = sitl_factory(n=2)
    gcs.send(1, A.MAVLink_param_request_list_message(2, 1))
    got = {}
    end = time.monotonic() + 5
    while time.monotonic() < end:
        for m in gcs.recv():
            if m.get_type() == "PARAM_VALUE" and m.get_srcSystem() == 2:
                got[m.param_index] = m
        if got and len(got) == next(iter(got.values())).param_count:
            break
    names = {m.param_id for m in got.values()}
    assert {"SYSID_THISMAV", "AIRSPEED_MIN", "AIRSPEED_MAX", "FS_LONG_TIMEOUT", "FENCE_ENABLE",
            "BATT_CAPACITY", "WP_RADIUS"} <= names
    assert len(got) == got[0].param_count
    sys_m = next(m for m in got.values() if m.param_id == "SYSID_THISMAV")
    assert sys_m.param_value == 2
    r = gcs.set_param(1, "WP_LOITER_RAD", 77.0)
    assert r.param_value == 77.0
    gcs.send(1, A.MAVLink_param_request_read_message(2, 1, b"WP_LOITER_RAD", -1))
    assert gcs.wait("PARAM_VALUE", 2, lambda m: m.param_id == "WP_LOITER_RAD").param_value == 77.0
    gcs.send(1, A.MAVLink_param_request_read_message(2, 1, b"", 0))
    assert gcs.wait("PARAM_VALUE", 2, lambda m: m.param_index == 0).param_id == got[0].param_id


def test_px4_params_bytewise_and_mode_encoding(sitl_factory):
    sitl, gcs = sitl_factory(n=1, profile="px4")
    hb = gcs.wait("HEARTBEAT", 1)
    assert hb.autopilot == A.MAV_AUTOPILOT_PX4
    gcs.send(0, A.MAVLink_param_request_read_message(1, 1, b"MAV_SYS_ID", -1))
    m = gcs.wait("PARAM_VALUE", 1, lambda m: m.param_id == "MAV_SYS_ID")
    assert m.param_type == A.MAV_PARAM_TYPE_INT32
    assert struct.unpack("<i", struct.pack("<f", m.param_value))[0] == 1
    # AUTO.LOITER (hold): main 4, sub 3
    assert gcs.command(0, A.MAV_CMD_DO_SET_MODE, 1, 4, 3) == A.MAV_RESULT_ACCEPTED
    hb = gcs.wait("HEARTBEAT", 1, lambda m: m.custom_mode == (4 << 16) | (3 << 24))
    assert hb.base_mode & A.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED


def test_prearm_refusal_then_arm(sitl_factory):
    sitl, gcs = sitl_factory(n=1)
    gcs.set_param(0, "SIM_GPS_DISABLE", 1, A.MAV_PARAM_TYPE_INT8)
    st = gcs.wait("SYS_STATUS", 1, lambda m: not m.onboard_control_sensors_health & A.MAV_SYS_STATUS_PREARM_CHECK)
    assert not st.onboard_control_sensors_health & A.MAV_SYS_STATUS_SENSOR_GPS
    assert gcs.command(0, A.MAV_CMD_COMPONENT_ARM_DISARM, 1) == A.MAV_RESULT_FAILED
    gcs.wait("STATUSTEXT", 1, lambda m: m.text.startswith("PreArm"))
    gcs.set_param(0, "SIM_GPS_DISABLE", 0, A.MAV_PARAM_TYPE_INT8)
    assert gcs.command(0, A.MAV_CMD_COMPONENT_ARM_DISARM, 1) == A.MAV_RESULT_ACCEPTED
    gcs.wait("HEARTBEAT", 1, lambda m: m.base_mode & A.MAV_MODE_FLAG_SAFETY_ARMED)
    gcs.wait("HOME_POSITION", 1)
    assert gcs.command(0, A.MAV_CMD_COMPONENT_ARM_DISARM, 0) == A.MAV_RESULT_ACCEPTED
    gcs.wait("HEARTBEAT", 1, lambda m: not m.base_mode & A.MAV_MODE_FLAG_SAFETY_ARMED)


def test_takeoff_modes_rtl_loiter_and_unsupported(sitl_factory):
    sitl, gcs = sitl_factory(n=1, speedup=10.0)
    assert gcs.command(0, A.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 30) == A.MAV_RESULT_FAILED  # disarmed
    arm_and_takeoff(gcs, 0, 30)
    gcs.wait("HEARTBEAT", 1, lambda m: m.custom_mode == 12, timeout=10)  # LOITER after takeoff
    ext = gcs.wait("EXTENDED_SYS_STATE", 1)
    assert ext.landed_state == A.MAV_LANDED_STATE_IN_AIR
    # in flight: disarm refused without force
    assert gcs.command(0, A.MAV_CMD_COMPONENT_ARM_DISARM, 0) == A.MAV_RESULT_FAILED
    for num in (15, 10, 11, 12, 0):
        assert gcs.command(0, A.MAV_CMD_DO_SET_MODE, 1, num) == A.MAV_RESULT_ACCEPTED
        gcs.wait("HEARTBEAT", 1, lambda m, n=num: m.custom_mode == n)
    assert gcs.command(0, A.MAV_CMD_DO_SET_MODE, 1, 99) == A.MAV_RESULT_DENIED
    gcs.send(0, A.MAVLink_set_mode_message(1, 1, 12))  # legacy SET_MODE
    ack = gcs.wait("COMMAND_ACK", 1, lambda m: m.command == 11)
    assert ack.result == A.MAV_RESULT_ACCEPTED and ack.target_system == 255 and ack.target_component == 190
    assert gcs.command(0, A.MAV_CMD_NAV_RETURN_TO_LAUNCH) == A.MAV_RESULT_ACCEPTED
    gcs.wait("HEARTBEAT", 1, lambda m: m.custom_mode == 11)
    lat, lon = sitl.geo.to_latlon(0.0, 0.0)
    assert gcs.command(0, A.MAV_CMD_NAV_LOITER_UNLIM, 0, 0, 80, 0, lat, lon, 50) == A.MAV_RESULT_ACCEPTED
    gcs.wait("HEARTBEAT", 1, lambda m: m.custom_mode == 12)
    assert sitl.aps[0].radius_m == 80
    assert gcs.command(0, A.MAV_CMD_DO_MOTOR_TEST) == A.MAV_RESULT_UNSUPPORTED
    assert gcs.command(0, A.MAV_CMD_DO_CHANGE_SPEED, 0, 18) == A.MAV_RESULT_ACCEPTED
    gcs.wait("VFR_HUD", 1, lambda m: abs(m.airspeed - 18) < 0.3, timeout=10)
    assert gcs.command(0, 12345) == A.MAV_RESULT_UNSUPPORTED


def _dist_m(sitl, m, lat, lon):
    x, y = sitl.geo.from_latlon(m.lat * 1e-7, m.lon * 1e-7)
    tx, ty = sitl.geo.from_latlon(lat, lon)
    return math.hypot(x - tx, y - ty) * sitl.mpu


def test_guided_reposition_heading_speed_altitude(sitl_factory):
    sitl, gcs = sitl_factory(n=1, speedup=20.0)
    gcs.set_param(0, "FENCE_ENABLE", 0, A.MAV_PARAM_TYPE_INT8)  # the path crosses obstacles
    arm_and_takeoff(gcs, 0, 30)
    assert gcs.command(0, A.MAV_CMD_DO_SET_MODE, 1, 15) == A.MAV_RESULT_ACCEPTED
    lat, lon = sitl.geo.to_latlon(0.3, 0.0)
    r = gcs.command(0, A.MAV_CMD_DO_REPOSITION, -1, 0, 0, 0, lat * 1e7, lon * 1e7, 50, use_int=True)
    assert r == A.MAV_RESULT_ACCEPTED
    gcs.wait("GLOBAL_POSITION_INT", 1, lambda m: _dist_m(sitl, m, lat, lon) < 150 and
             abs(m.relative_alt - 50000) < 2000, timeout=20)
    assert gcs.command(0, A.MAV_CMD_GUIDED_CHANGE_HEADING, 1, 270) == A.MAV_RESULT_ACCEPTED
    gcs.wait("VFR_HUD", 1, lambda m: abs(m.heading - 270) <= 2, timeout=10)
    assert gcs.command(0, A.MAV_CMD_GUIDED_CHANGE_SPEED, 0, 12) == A.MAV_RESULT_ACCEPTED
    gcs.wait("VFR_HUD", 1, lambda m: abs(m.airspeed - 12) < 0.3, timeout=10)
    assert gcs.command(0, A.MAV_CMD_GUIDED_CHANGE_ALTITUDE, 0, 0, 0, 0, 0, 0, 40) == A.MAV_RESULT_ACCEPTED
    gcs.wait("GLOBAL_POSITION_INT", 1, lambda m: abs(m.relative_alt - 40000) < 500, timeout=10)
    assert gcs.command(0, A.MAV_CMD_DO_SET_MODE, 1, 12) == A.MAV_RESULT_ACCEPTED
    assert gcs.command(0, A.MAV_CMD_GUIDED_CHANGE_SPEED, 0, 12) == A.MAV_RESULT_FAILED  # not GUIDED


def _stream_velocity(gcs, i, vn, ve, seconds, rate=10.0):
    end = time.monotonic() + seconds
    mask = 0b110111000111  # velocity only
    while time.monotonic() < end:
        gcs.send(i, A.MAVLink_set_position_target_local_ned_message(
            0, i + 1, 1, A.MAV_FRAME_LOCAL_NED, mask, 0, 0, 0, vn, ve, 0, 0, 0, 0, 0, 0))
        gcs.collect(1.0 / rate)


def test_px4_offboard_needs_stream_then_flies_velocity_and_times_out(sitl_factory):
    sitl, gcs = sitl_factory(n=1, profile="px4", speedup=5.0)
    gcs.set_param(0, "GF_ACTION", 0, A.MAV_PARAM_TYPE_INT32)  # no fence action: west is out of bounds
    arm_and_takeoff(gcs, 0, 30)
    offboard = (1, 6, 0)
    assert gcs.command(0, A.MAV_CMD_DO_SET_MODE, *offboard) == A.MAV_RESULT_DENIED
    _stream_velocity(gcs, 0, 0.0, -15.0, 0.5)  # west at 15 m/s
    assert gcs.command(0, A.MAV_CMD_DO_SET_MODE, *offboard) == A.MAV_RESULT_ACCEPTED
    gcs.wait("HEARTBEAT", 1, lambda m: m.custom_mode == 6 << 16)
    _stream_velocity(gcs, 0, 0.0, -15.0, 1.5)
    hud = gcs.wait("VFR_HUD", 1)
    assert abs(hud.heading - 270) <= 3 and abs(hud.airspeed - 15) < 0.5
    # stop streaming: setpoint timeout → HOLD (AUTO.LOITER), announced
    gcs.wait("STATUSTEXT", 1, lambda m: "setpoint timeout" in m.text, timeout=5)
    gcs.wait("HEARTBEAT", 1, lambda m: m.custom_mode == (4 << 16) | (3 << 24))


def test_messages_for_other_systems_are_counted(sitl_factory):
    sitl, gcs = sitl_factory(n=1)
    gcs.send(0, A.MAVLink_command_long_message(99, 1, A.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0))
    gcs.collect(0.5)
    assert sitl.counters["rx_not_for_us"] >= 1
    assert not sitl.aps[0].armed


def test_targets_as_adsb_from_the_env_world(sitl_factory):
    sitl, gcs = sitl_factory(n=1, speedup=10.0)
    first = {}
    end = time.monotonic() + 5
    while time.monotonic() < end and len(first) < 2:
        for m in gcs.recv():
            if m.get_type() == "ADSB_VEHICLE" and m.get_srcSystem() == 200:
                first.setdefault(m.callsign, m)
    assert sorted(first) == ["TGT0", "TGT1"]
    later = gcs.wait("ADSB_VEHICLE", 200, lambda m: m.callsign == "TGT0" and
                     (m.lat, m.lon) != (first["TGT0"].lat, first["TGT0"].lon), timeout=5)
    assert later.flags & A.ADSB_FLAGS_VALID_COORDS


def test_messages_for_another_fleet_vehicle_are_left_to_it(sitl_factory):
    # a GCS on one port sends each datagram to every vehicle: vehicle 2 gets its own copy
    sitl, gcs = sitl_factory(n=2)
    gcs.send(0, A.MAVLink_command_long_message(2, 1, A.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0))
    msgs = gcs.collect(0.5)
    assert not [m for m in msgs if m.get_type() == "COMMAND_ACK"]
    assert not sitl.aps[1].armed and not sitl.aps[0].armed and sitl.counters["rx_not_for_us"] == 1


def test_fast_frames_decode_like_pymavlink():
    from uavbridge.mavlink.codec import FastFrame, pack
    enc = A.MAVLink(None, srcSystem=7, srcComponent=1)
    dec = A.MAVLink(None)
    f = FastFrame(A.MAVLink_global_position_int_message)
    fields = (1234, 473977420, 85455940, 548000, 60000, -120, 340, 5, 27000)
    m = dec.parse_buffer(f.frame(enc, *fields))[0]
    assert [getattr(m, k) for k in m.fieldnames] == list(fields) and m.get_srcSystem() == 7
    assert m.get_seq() == 0
    ref = pack(enc, A.MAVLink_global_position_int_message(*fields))
    assert dec.parse_buffer(ref)[0].get_seq() == 1  # one sequence counter for both paths


def test_start_air_is_the_env_initial_state(sitl_factory):
    sitl, gcs = sitl_factory(n=3, start="air")
    for sysid in (1, 2, 3):
        hb = gcs.wait("HEARTBEAT", sysid, lambda m: m.base_mode & A.MAV_MODE_FLAG_SAFETY_ARMED)
        assert hb.custom_mode == 12  # LOITER
    g = gcs.wait("GLOBAL_POSITION_INT", 2)
    assert abs(g.relative_alt - sitl.mission.world.altitude * 1000) < 2000
    x, y = sitl.geo.from_latlon(g.lat * 1e-7, g.lon * 1e-7)
    assert abs(x - sitl.world.uav0[1, 0]) < 0.2 and abs(y - sitl.world.uav0[1, 1]) < 0.2


def test_state_log_mcap(tmp_path):
    from mcap.reader import make_reader

    from uavbridge.sitl.options import SitlOptions
    from uavbridge.sitl.server import Sitl
    path = tmp_path / "s.mcap"
    sitl = Sitl(SitlOptions(n=2, speedup=50, gcs_port=0, api_port_base=0, local_port_base=0,
                            tracker_port=0, log=str(path)))
    sitl.open()
    try:
        sitl.run(max_sim_s=1.0)
    finally:
        sitl.close()
    with open(path, "rb") as f:
        msgs = [m for _, _, m in make_reader(f).iter_messages()]
    assert len(msgs) == 10 and msgs[-1].log_time == 1_000_000_000


def test_ardupilot_guided_position_target_global_int(sitl_factory):
    sitl, gcs = sitl_factory(n=1, speedup=20.0)
    gcs.set_param(0, "FENCE_ENABLE", 0, A.MAV_PARAM_TYPE_INT8)
    gcs.set_param(0, "GUID_TIMEOUT", 30.0)
    arm_and_takeoff(gcs, 0, 30)
    assert gcs.command(0, A.MAV_CMD_DO_SET_MODE, 1, 15) == A.MAV_RESULT_ACCEPTED
    lat, lon = sitl.geo.to_latlon(-0.4, -0.3)
    mask = 0b110111111000  # position only
    gcs.send(0, A.MAVLink_set_position_target_global_int_message(
        0, 1, 1, A.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, mask, int(lat * 1e7), int(lon * 1e7), 45,
        0, 0, 0, 0, 0, 0, 0, 0))
    gcs.wait("GLOBAL_POSITION_INT", 1, lambda m: _dist_m(sitl, m, lat, lon) < 150 and
             abs(m.relative_alt - 45000) < 2000, timeout=20)


def test_px4_reposition_holds_at_the_point(sitl_factory):
    sitl, gcs = sitl_factory(n=1, profile="px4", speedup=20.0)
    gcs.set_param(0, "GF_ACTION", 0, A.MAV_PARAM_TYPE_INT32)
    arm_and_takeoff(gcs, 0, 30)
    lat, lon = sitl.geo.to_latlon(0.2, -0.6)
    amsl = sitl.geo.alt0 + 50  # PX4 reads COMMAND_LONG altitude as AMSL
    assert gcs.command(0, A.MAV_CMD_DO_REPOSITION, -1, 1, 0, 0, lat, lon, amsl) == A.MAV_RESULT_ACCEPTED
    gcs.wait("HEARTBEAT", 1, lambda m: m.custom_mode == (4 << 16) | (3 << 24))
    gcs.wait("GLOBAL_POSITION_INT", 1, lambda m: _dist_m(sitl, m, lat, lon) < 150 and
             abs(m.relative_alt - 50000) < 2000, timeout=20)
