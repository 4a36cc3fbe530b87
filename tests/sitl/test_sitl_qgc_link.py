"""What QGroundControl's (and MAVProxy's, MAVSDK's) connect sequence needs of the link:
PROTOCOL_VERSION, handler faults that never stop the SITL, addressing on a shared GCS port,
MAVFTP refusals, exact message rates (pymavlink clients on loopback)."""

from __future__ import annotations

import os
import struct
import subprocess
import sys
import time
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav
from pymavlink.generator.mavcrc import x25crc

from sitl_client import mission_item, running_sitl

A = mav
HERE = Path(__file__).parent
PROTOCOL_VERSION, PROTOCOL_VERSION_CRC = 300, 217  # common.xml; not in pymavlink's dialect


def _raw_frames(data: bytes, crc_extra: int):
    """(msgid, sysid, payload, crc_ok) of the MAVLink 2 frames in a datagram, unknown ids too."""
    i = 0
    while i + 12 <= len(data):
        if data[i] != 0xFD:
            i += 1
            continue
        plen, incompat = data[i + 1], data[i + 2]
        msgid = data[i + 7] | data[i + 8] << 8 | data[i + 9] << 16
        crc = data[i + 10 + plen] | data[i + 11 + plen] << 8
        ok = x25crc(data[i + 1:i + 10 + plen] + bytes((crc_extra,))).crc == crc
        yield msgid, data[i + 5], data[i + 10:i + 10 + plen], ok
        i += 12 + plen + (13 if incompat & 1 else 0)


def _protocol_version(gcs, sysid: int, timeout: float = 3.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        try:
            data, _ = gcs.sock.recvfrom(65535)
        except OSError:
            continue
        for msgid, sid, payload, ok in _raw_frames(data, PROTOCOL_VERSION_CRC):
            if msgid == PROTOCOL_VERSION and sid == sysid:
                return payload, ok
    raise TimeoutError("no PROTOCOL_VERSION")


def test_px4_request_message_protocol_version_answers_and_keeps_flying(sitl_factory):
    sitl, gcs = sitl_factory(n=1, profile="px4")
    assert gcs.command(0, A.MAV_CMD_REQUEST_MESSAGE, PROTOCOL_VERSION) == A.MAV_RESULT_ACCEPTED
    payload, ok = _protocol_version(gcs, 1)
    assert ok  # framed with common.xml's CRC extra: QGC decodes it
    version, vmin, vmax = struct.unpack("<HHH", (bytes(payload) + bytes(22))[:6])
    assert (version, vmin, vmax) == (200, 100, 200)
    assert gcs.command(0, A.MAV_CMD_REQUEST_PROTOCOL_VERSION, 1) == A.MAV_RESULT_ACCEPTED
    _protocol_version(gcs, 1)
    gcs.wait("HEARTBEAT", 1, timeout=3)  # still serving
    assert sitl.counters["handler_error"] == 0


def test_a_raising_handler_or_answer_never_stops_the_sitl(sitl_factory, capfd):
    sitl, gcs = sitl_factory(n=1)

    def boom(*a, **k):
        raise RuntimeError("injected")

    real_build = sitl.msgs.build
    sitl.msgs.build = lambda msgid, i: boom() if msgid == A.MAVLINK_MSG_ID_AUTOPILOT_VERSION \
        else real_build(msgid, i)
    sitl.inbound._handlers[A.MAVLINK_MSG_ID_PARAM_REQUEST_READ] = boom
    for _ in range(3):
        gcs.command(0, A.MAV_CMD_REQUEST_MESSAGE, A.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
        gcs.send(0, A.MAVLink_param_request_read_message(1, 1, b"WP_RADIUS", -1))
    gcs.collect(0.3)
    t0 = gcs.wait("GLOBAL_POSITION_INT", 1).time_boot_ms
    assert gcs.wait("GLOBAL_POSITION_INT", 1, lambda m: m.time_boot_ms > t0 + 500).time_boot_ms
    assert gcs.command(0, A.MAV_CMD_COMPONENT_ARM_DISARM, 1) == A.MAV_RESULT_ACCEPTED
    assert sitl.counters["handler_error"] == 6
    err = capfd.readouterr().err
    assert err.count("RuntimeError('injected')") >= 2
    assert err.count("error handling PARAM_REQUEST_READ") == 1  # once per kind
    assert err.count("error answering AUTOPILOT_VERSION") == 1


def test_fault_log_prints_once_per_kind_then_a_summary_per_interval(capfd, monkeypatch):
    from collections import Counter

    from uavbridge.sitl import faults
    now = [100.0]
    monkeypatch.setattr(faults.time, "monotonic", lambda: now[0])
    log = faults.FaultLog(Counter())
    for k in range(5):
        try:
            raise ValueError(k)
        except ValueError as e:
            log.record("handling X", e)
        now[0] += 1.0
    now[0] += faults.SUMMARY_S
    try:
        raise ValueError("late")
    except ValueError as e:
        log.record("handling X", e)
    err = capfd.readouterr().err
    assert log.counters["handler_error"] == 6
    assert err.count("sitl: error handling X") == 2 and "5 more" in err.splitlines()[-1]


# -- one GCS port, every datagram to every vehicle (QGC, MAVProxy udpin) ---------------------
def _count(msgs, mtype, **want):
    return [m for m in msgs if m.get_type() == mtype
            and all(getattr(m, k) == v for k, v in want.items())]


def test_a_command_to_one_of_six_is_acked_once(sitl_factory):
    sitl, gcs = sitl_factory(n=6)
    gcs.collect(0.3)
    gcs.send_all(A.MAVLink_command_long_message(3, 1, A.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0))
    acks = _count(gcs.collect(1.0), "COMMAND_ACK", command=A.MAV_CMD_COMPONENT_ARM_DISARM)
    assert [(a.get_srcSystem(), a.result) for a in acks] == [(3, A.MAV_RESULT_ACCEPTED)]
    assert [ap.armed for ap in sitl.aps] == [False, False, True, False, False, False]
    # a broadcast (target 0) is handled by every vehicle exactly once
    gcs.send_all(A.MAVLink_command_long_message(0, 0, A.MAV_CMD_REQUEST_MESSAGE, 0,
                                                A.MAVLINK_MSG_ID_AUTOPILOT_VERSION, 0, 0, 0, 0, 0, 0))
    got = gcs.collect(1.0)
    acks = _count(got, "COMMAND_ACK", command=A.MAV_CMD_REQUEST_MESSAGE)
    assert sorted(a.get_srcSystem() for a in acks) == [1, 2, 3, 4, 5, 6]
    assert sorted(m.get_srcSystem() for m in _count(got, "AUTOPILOT_VERSION")) == [1, 2, 3, 4, 5, 6]


def test_param_list_to_one_system_answers_only_that_system(sitl_factory):
    sitl, gcs = sitl_factory(n=6)
    gcs.send_all(A.MAVLink_param_request_list_message(2, 1))
    vals = _count(gcs.collect(2.0), "PARAM_VALUE")
    n = len(sitl.aps[1].params)
    assert {m.get_srcSystem() for m in vals} == {2}
    assert sorted(m.param_index for m in vals) == list(range(n))


def test_mission_upload_to_one_of_six_requests_each_item_once(sitl_factory):
    sitl, gcs = sitl_factory(n=6)
    lat, lon = sitl.geo.to_latlon(0.0, 0.0)
    items = [mission_item(k, A.MAV_CMD_NAV_WAYPOINT, lat + 0.001 * k, lon, 40, sysid=4) for k in range(3)]
    gcs.send_all(A.MAVLink_mission_count_message(4, 1, 3, 0))
    requests, ack, end = [], None, time.monotonic() + 5
    while ack is None and time.monotonic() < end and len(requests) < 30:
        for m in gcs.recv():
            if m.get_type() in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
                requests.append((m.get_srcSystem(), m.seq))
                gcs.send_all(items[m.seq])
            elif m.get_type() == "MISSION_ACK":
                ack = (m.get_srcSystem(), m.type)
    gcs.collect(0.5)
    assert requests == [(4, 0), (4, 1), (4, 2)]
    assert ack == (4, A.MAV_MISSION_ACCEPTED)
    assert len(sitl.aps[3].items[0]) == 3 and all(not ap.items[0] for k, ap in enumerate(sitl.aps) if k != 3)


@pytest.mark.skipif(__import__("importlib").util.find_spec("mavsdk") is None,
                    reason="mavsdk not installed (scripts/setup.sh)")
def test_mavsdk_mission_raw_upload_to_one_of_six_over_the_gcs_port():
    with running_sitl(n=6, profile="px4", speedup=2.0) as (sitl, port):
        lat, lon = sitl.geo.to_latlon(0.0, 0.0)
        r = subprocess.run([sys.executable, str(HERE / "mavsdk_client.py"), str(port), str(lat), str(lon),
                            "--mission-only", "5"], capture_output=True, text=True, timeout=90,
                           env={**os.environ})
        assert r.returncode == 0 and "DONE" in r.stdout, r.stdout + r.stderr[-3000:]
        assert len(sitl.aps[4].items[0]) == 3
        assert all(not ap.items[0] for k, ap in enumerate(sitl.aps) if k != 4)


# -- MAVFTP ----------------------------------------------------------------------------------
FTP_OPEN_RO, FTP_LIST_DIR, FTP_NAK, FTP_ERR_FILE_NOT_FOUND = 4, 3, 129, 10  # MAVFTP spec


def _ftp(gcs, opcode: int, path: str, seq: int = 7):
    data = path.encode()
    p = bytearray(251)
    p[0:2] = seq.to_bytes(2, "little")
    p[3], p[4] = opcode, len(data)
    p[12:12 + len(data)] = data
    gcs.send(0, A.MAVLink_file_transfer_protocol_message(0, 1, 1, list(p)))
    m = gcs.wait("FILE_TRANSFER_PROTOCOL", 1, timeout=3)
    return bytes(m.payload)


@pytest.mark.parametrize("profile", ["ardupilot", "px4"])
def test_mavftp_open_is_refused_file_not_found(sitl_factory, profile):
    sitl, gcs = sitl_factory(n=1, profile=profile)
    for op, path in ((FTP_OPEN_RO, "@PARAM/param.pck"), (FTP_OPEN_RO, "/fs/microsd/x.txt"),
                     (FTP_LIST_DIR, "/")):
        r = _ftp(gcs, op, path)
        assert int.from_bytes(r[0:2], "little") == 8  # seq + 1
        assert (r[3], r[4], r[5], r[12]) == (FTP_NAK, 1, op, FTP_ERR_FILE_NOT_FOUND), (op, path, r[:13])


# -- SET_MESSAGE_INTERVAL / GET_MESSAGE_INTERVAL ---------------------------------------------
@pytest.mark.parametrize("hz", [20.0, 7.0])
def test_message_interval_rate_is_exact_on_average(sitl_factory, hz):
    sitl, gcs = sitl_factory(n=1, speedup=10.0)
    gpi = A.MAVLINK_MSG_ID_GLOBAL_POSITION_INT
    us = int(1e6 / hz)
    assert gcs.command(0, A.MAV_CMD_SET_MESSAGE_INTERVAL, gpi, us) == A.MAV_RESULT_ACCEPTED
    gcs.send(0, A.MAVLink_command_long_message(1, 1, A.MAV_CMD_GET_MESSAGE_INTERVAL, 0, gpi, 0, 0, 0, 0, 0, 0))
    mi = gcs.wait("MESSAGE_INTERVAL", 1, lambda m: m.message_id == gpi)
    assert mi.interval_us == us
    gcs.collect(0.2)
    t, end = [], time.monotonic() + 10
    while time.monotonic() < end and (len(t) < 2 or t[-1] - t[0] < 6000):
        t += [m.time_boot_ms for m in gcs.recv() if m.get_type() == "GLOBAL_POSITION_INT"]
    rate = (len(t) - 1) / ((t[-1] - t[0]) / 1000)
    assert abs(rate - hz) / hz < 0.01, (rate, hz)
