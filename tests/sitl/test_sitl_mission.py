"""Mission/fence/rally protocol round trips, AUTO flight, failsafes (pymavlink)."""

from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as mav

from sitl_client import REL, arm_and_takeoff, mission_item, upload

A = mav


def _item(seq, cmd, lat=0.0, lon=0.0, alt=0.0, p1=0.0, frame=REL, mtype=0):
    return mission_item(seq, cmd, lat, lon, alt, p1, frame, mtype)


def download(gcs, mtype=0, i=0):
    gcs.send(i, A.MAVLink_mission_request_list_message(i + 1, 1, mtype))
    n = gcs.wait("MISSION_COUNT", i + 1, lambda m: m.mission_type == mtype).count
    out = []
    for seq in range(n):
        gcs.send(i, A.MAVLink_mission_request_int_message(i + 1, 1, seq, mtype))
        out.append(gcs.wait("MISSION_ITEM_INT", i + 1, lambda m, s=seq: m.seq == s))
    gcs.send(i, A.MAVLink_mission_ack_message(i + 1, 1, A.MAV_MISSION_ACCEPTED, mtype))
    return out


def test_mission_round_trip_auto_flight_clear_set_current(sitl_factory):
    sitl, gcs = sitl_factory(n=1, speedup=25.0)
    gcs.set_param(0, "FENCE_ENABLE", 0, A.MAV_PARAM_TYPE_INT8)
    g = sitl.geo
    wps = [g.to_latlon(-0.6, -0.9), g.to_latlon(-0.6, -0.6), g.to_latlon(-0.3, -0.6)]
    items = [_item(0, 16)] + [_item(k + 1, 16, la, lo, 40) for k, (la, lo) in enumerate(wps)]
    assert upload(gcs, items) == A.MAV_MISSION_ACCEPTED
    back = download(gcs)
    assert len(back) == 4 and back[0].frame == A.MAV_FRAME_GLOBAL  # ArduPilot: item 0 is home
    for a, b in zip(items[1:], back[1:]):
        assert (a.x, a.y, a.z, a.command) == (b.x, b.y, b.z, b.command)
    assert gcs.command(0, A.MAV_CMD_DO_SET_MODE, 1, 10) == A.MAV_RESULT_ACCEPTED
    assert gcs.command(0, A.MAV_CMD_COMPONENT_ARM_DISARM, 1) == A.MAV_RESULT_ACCEPTED
    for seq in (1, 2, 3):
        gcs.wait("MISSION_ITEM_REACHED", 1, lambda m, s=seq: m.seq == s, timeout=30)
    # set current and clear
    gcs.send(0, A.MAVLink_mission_set_current_message(1, 1, 2))
    gcs.wait("MISSION_CURRENT", 1, lambda m: m.seq == 2)
    gcs.send(0, A.MAVLink_mission_clear_all_message(1, 1, 0))
    assert gcs.wait("MISSION_ACK", 1).type == A.MAV_MISSION_ACCEPTED
    assert len(download(gcs)) == 1


def test_mission_errors_use_spec_codes(sitl_factory):
    sitl, gcs = sitl_factory(n=1)
    bad = [_item(0, 16), _item(1, A.MAV_CMD_DO_MOTOR_TEST)]
    assert upload(gcs, bad) == A.MAV_MISSION_UNSUPPORTED
    bad_frame = [_item(0, 16), _item(1, 16, 47.4, 8.5, 40, frame=A.MAV_FRAME_LOCAL_NED)]
    assert upload(gcs, bad_frame) == A.MAV_MISSION_UNSUPPORTED_FRAME
    gcs.send(0, A.MAVLink_mission_count_message(1, 1, 5000, 0))
    assert gcs.wait("MISSION_ACK", 1).type == A.MAV_MISSION_NO_SPACE
    gcs.send(0, A.MAVLink_mission_request_int_message(1, 1, 7, 0))
    assert gcs.wait("MISSION_ACK", 1).type == A.MAV_MISSION_INVALID_SEQUENCE


def test_fence_serves_obstacles_and_rally_round_trip(sitl_factory):
    sitl, gcs = sitl_factory(n=1)
    fence = download(gcs, A.MAV_MISSION_TYPE_FENCE)
    obst = sitl.world.obstacles()
    circles = [f for f in fence if f.command == A.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION]
    assert len(circles) == len(obst) > 0
    for c, (x, y, r) in zip(circles, obst):
        assert abs(c.param1 - r * sitl.mpu) < 1e-3
        cx, cy = sitl.geo.from_latlon_e7(c.x, c.y)
        assert abs(cx - x) < 1e-4 and abs(cy - y) < 1e-4  # degE7 quantization: < 3 cm
    assert sum(f.command == A.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION for f in fence) == 4
    la, lo = sitl.geo.to_latlon(0.5, 0.5)
    rally = [_item(0, A.MAV_CMD_NAV_RALLY_POINT, la, lo, 50, mtype=2)]
    assert upload(gcs, rally, 2) == A.MAV_MISSION_ACCEPTED
    assert [(r.x, r.y) for r in download(gcs, 2)] == [(rally[0].x, rally[0].y)]
    bad_poly = [_item(0, A.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, la, lo, p1=3, mtype=1)]
    assert upload(gcs, bad_poly, 1) == A.MAV_MISSION_INVALID_PARAM1


def test_fence_breach_rtl(sitl_factory):
    sitl, gcs = sitl_factory(n=1, speedup=10.0)
    arm_and_takeoff(gcs, 0, 30)
    g = gcs.wait("GLOBAL_POSITION_INT", 1)
    circle = [_item(0, A.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION, g.lat * 1e-7, g.lon * 1e-7, p1=300, mtype=1)]
    assert upload(gcs, circle, 1) == A.MAV_MISSION_ACCEPTED
    gcs.wait("STATUSTEXT", 1, lambda m: m.text.startswith("Fence breach"), timeout=5)
    gcs.wait("HEARTBEAT", 1, lambda m: m.custom_mode == 11)


def test_battery_low_rtl(sitl_factory):
    sitl, gcs = sitl_factory(n=1, speedup=10.0)
    gcs.set_param(0, "FENCE_ENABLE", 0, A.MAV_PARAM_TYPE_INT8)
    arm_and_takeoff(gcs, 0, 30)
    gcs.set_param(0, "BATT_LOW_MAH", 4999, A.MAV_PARAM_TYPE_INT32)
    gcs.wait("STATUSTEXT", 1, lambda m: "battery low" in m.text, timeout=5)
    gcs.wait("HEARTBEAT", 1, lambda m: m.custom_mode == 11)


def test_gcs_heartbeat_loss_rtl(sitl_factory):
    sitl, gcs = sitl_factory(n=1, speedup=10.0)
    gcs.set_param(0, "FENCE_ENABLE", 0, A.MAV_PARAM_TYPE_INT8)
    gcs.set_param(0, "FS_GCS_ENABL", 1, A.MAV_PARAM_TYPE_INT8)  # ArduPlane ships it off
    gcs.set_param(0, "FS_LONG_ACTN", 1, A.MAV_PARAM_TYPE_INT8)  # RTL (default 0: continue)
    gcs.set_param(0, "FS_LONG_TIMEOUT", 1.0)
    hb = A.MAVLink_heartbeat_message(A.MAV_TYPE_GCS, A.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3)
    gcs.send(0, hb)
    arm_and_takeoff(gcs, 0, 30)  # takes > 1 s only if slow; keep the GCS alive meanwhile
    gcs.send(0, hb)
    assert sitl.aps[0].mode.value == "LOITER" or sitl.aps[0].mode.value == "TAKEOFF"
    gcs.wait("STATUSTEXT", 1, lambda m: m.text.startswith("GCS Failsafe On"), timeout=5)
    gcs.wait("HEARTBEAT", 1, lambda m: m.custom_mode == 11)
