"""Signing, fuzzed datagrams, determinism across speedups, CLI errors and Ctrl-C."""

from __future__ import annotations

import random
import signal
import subprocess
import sys
import time

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st
from pymavlink.dialects.v20 import ardupilotmega as mav

from sitl_client import Gcs

A = mav
KEY = bytes(range(32))
ARM = A.MAV_CMD_COMPONENT_ARM_DISARM


def _until(cond, timeout=5.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end and not cond():
        time.sleep(0.02)
    return cond()


def _arm_msg():
    return A.MAVLink_command_long_message(1, 1, ARM, 0, 1, 0, 0, 0, 0, 0, 0)


def test_signing_accepts_signed_rejects_unsigned_wrong_and_replayed(sitl_factory):
    sitl, gcs = sitl_factory(n=1, key=KEY, gcs_key=KEY)
    hb = gcs.wait("HEARTBEAT", 1)
    assert any(d[0] == 0xFD and d[2] & 1 for d in gcs.raw)  # outgoing frames are signed
    # unsigned → rejected
    plain = Gcs()
    plain.sitl = sitl
    try:
        plain.send(0, _arm_msg())
        assert _until(lambda: sitl.counters["rx_unsigned_rejected"] >= 1) and not sitl.aps[0].armed
    finally:
        plain.close()
    # wrong key → rejected
    wrong = Gcs(key=bytes(32))
    wrong.sitl = sitl
    try:
        wrong.send(0, _arm_msg())
        assert _until(lambda: sitl.counters["rx_bad_signature"] >= 1) and not sitl.aps[0].armed
    finally:
        wrong.close()
    # right key → accepted; the same bytes again → replay, rejected
    buf = gcs.send(0, _arm_msg())
    assert gcs.wait("COMMAND_ACK", 1, lambda m: m.command == ARM).result == A.MAV_RESULT_ACCEPTED
    disarm = gcs.send(0, A.MAVLink_command_long_message(1, 1, ARM, 0, 0, 0, 0, 0, 0, 0, 0))
    gcs.wait("COMMAND_ACK", 1, lambda m: m.command == ARM)
    assert not sitl.aps[0].armed
    gcs.send_raw(0, buf)  # replay of the old arm
    assert _until(lambda: sitl.counters["rx_replay"] >= 1) and not sitl.aps[0].armed
    assert hb.get_srcSystem() == 1 and disarm


def test_without_key_unsigned_works(sitl_factory):
    sitl, gcs = sitl_factory(n=1)
    assert gcs.command(0, ARM, 1) == A.MAV_RESULT_ACCEPTED


def _valid_frames():
    m = A.MAVLink(None, srcSystem=255, srcComponent=190)
    return [A.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0).pack(m),
            A.MAVLink_param_request_list_message(1, 1).pack(m),
            A.MAVLink_mission_count_message(1, 1, 3, 0).pack(m),
            A.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3).pack(m),
            A.MAVLink_set_position_target_local_ned_message(0, 1, 1, 1, 0, 1, 2, 3, 4, 5, 6, 0, 0, 0, 0, 0).pack(m)]


def test_fuzzed_datagrams_leave_it_alive_and_serving(sitl_factory):
    sitl, gcs = sitl_factory(n=1, speedup=2.0)
    rnd = random.Random(1234)
    frames = _valid_frames()

    @settings(max_examples=300, deadline=None, suppress_health_check=list(HealthCheck))
    @given(st.binary(min_size=0, max_size=300))
    def random_bytes(data):
        gcs.send_raw(0, data)

    random_bytes()
    for _ in range(1500):  # mutations of valid frames: flips, truncation, splices
        f = bytearray(rnd.choice(frames))
        op = rnd.randrange(4)
        if op == 0:
            f[rnd.randrange(len(f))] ^= 1 << rnd.randrange(8)
        elif op == 1:
            f = f[:rnd.randrange(len(f))]
        elif op == 2:
            f = f + bytearray(rnd.choice(frames))[:rnd.randrange(20)]
        else:
            f[rnd.randrange(1, 10)] = rnd.randrange(256)  # header field
        gcs.send_raw(0, bytes(f))
    c = sitl.counters
    _until(lambda: c["rx_datagrams"] >= 1800)
    assert c["rx_bad_crc"] > 0 and c["rx_truncated"] > 0 and c["rx_garbage"] > 0
    assert c["handler_error"] == 0
    # still serving
    gcs.send(0, A.MAVLink_param_request_read_message(1, 1, b"WP_RADIUS", -1))
    gcs.wait("PARAM_VALUE", 1, lambda m: m.param_id == "WP_RADIUS")


def _trajectory(sitl_factory, speedup: float, sim_s: float = 6.0, n: int = 3):
    """Positions of n vehicles, keyed by (sysid, ms since that vehicle armed), for a fixed
    command sequence: upload a one-waypoint mission, AUTO, arm. The env twin: the realistic
    vehicle's GPS fixes keep their own clock, so its samples shift with the arming tick."""
    sitl, gcs = sitl_factory(n=n, speedup=speedup, seed=7, fidelity="env")
    t_arm = {}
    for i in range(n):
        assert gcs.command(i, A.MAV_CMD_SET_MESSAGE_INTERVAL, 33, 20_000) == 0  # every tick
        la, lo = sitl.geo.to_latlon(0.2 * i - 0.2, -0.5)
        gcs.send(i, A.MAVLink_mission_count_message(i + 1, 1, 2, 0))
        for seq in (0, 1):
            gcs.wait("MISSION_REQUEST_INT", i + 1, lambda m, s=seq: m.seq == s)
            gcs.send(i, A.MAVLink_mission_item_int_message(i + 1, 1, seq, 6, 16, 0, 1, 0, 0, 0, 0,
                                                           int(la * 1e7), int(lo * 1e7), 40, 0))
        gcs.wait("MISSION_ACK", i + 1)
        gcs.send(i, A.MAVLink_param_set_message(i + 1, 1, b"FENCE_ENABLE", 0, A.MAV_PARAM_TYPE_INT8))
        assert gcs.command(i, A.MAV_CMD_DO_SET_MODE, 1, 10) == 0
        assert gcs.command(i, ARM, 1) == 0
        t_arm[i + 1] = gcs.wait("HOME_POSITION", i + 1).time_usec // 1000
    traj = {}
    end = time.monotonic() + sim_s / speedup + 10
    while time.monotonic() < end:
        for m in gcs.recv():
            k = m.get_srcSystem()
            if m.get_type() == "GLOBAL_POSITION_INT" and k in t_arm and m.time_boot_ms >= t_arm[k]:
                traj[(k, m.time_boot_ms - t_arm[k])] = (m.lat, m.lon, m.relative_alt, m.hdg)
        if traj and all(max(t for (kk, t) in traj if kk == k) >= sim_s * 1000 for k in t_arm
                        if any(kk == k for kk, _ in traj)) and len({kk for kk, _ in traj}) == n:
            break
    return traj


def test_same_commands_same_trajectory_at_any_speedup(sitl_factory):
    # 20×, not more: at 60× the 50 Hz streams of 3 vehicles are 9,000 datagrams/s and on a
    # loaded machine the test's own reader drops some (the socket buffer fills)
    slow = _trajectory(sitl_factory, 3.0)
    fast = _trajectory(sitl_factory, 20.0)
    common = sorted(set(slow) & set(fast))
    assert len(common) > 3 * 150  # > 3 s of 50 Hz samples per vehicle
    assert [slow[t] for t in common] == [fast[t] for t in common]
    assert max(slow[t][2] for t in common) > 10_000  # they really took off and flew


def _cli(*args, timeout=60):
    return subprocess.run([sys.executable, "-m", "uavbridge.cli", "sitl", *args], capture_output=True,
                          text=True, timeout=timeout)


@pytest.mark.parametrize("args, needle", [
    (["--n", "0"], "--n"),
    (["--mission", "nope"], "nope"),
    (["--speedup", "-1"], "--speedup"),
    (["--signing-key-file", "/nonexistent/key"], "/nonexistent/key"),
])
def test_cli_bad_input_exits_2_with_one_line(args, needle, capsys):
    ports = ["--port-base", "0", "--gcs-port", "0", "--api-port-base", "0", "--tracker-port", "0"]
    if args[0] == "--n":  # one real process: nothing but the line reaches its stderr
        r = _cli(*args, *ports)
        rc, err = r.returncode, r.stderr
    else:  # the others in this process: main() is all the console script runs
        from uavbridge.cli import main
        rc = main(["sitl", *args, *ports])
        err = capsys.readouterr().err
    assert rc == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0] and lines[0].startswith("uavbridge sitl: error:")


def test_cli_port_in_use_exits_2(tmp_path):
    import socket
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    try:
        r = _cli("--n", "1", "--port-base", str(s.getsockname()[1]), "--gcs-port", "0",
                 "--api-port-base", "0", "--tracker-port", "0")
        assert r.returncode == 2 and "vehicle 1" in r.stderr and "bind" in r.stderr
    finally:
        s.close()


def test_cli_ctrl_c_stops_cleanly():
    # SIGUSR1 dumps every thread's stack (faulthandler): if Ctrl-C ever hangs, the failure
    # shows where. The child gets SIGINT's default disposition: a test run started in the
    # background of a non-interactive shell inherits SIGINT *ignored*, and Python then
    # installs no KeyboardInterrupt handler (the SITL served on, Ctrl-C never arrived).
    code = ("import faulthandler, signal, sys; faulthandler.register(signal.SIGUSR1); "
            "from uavbridge.cli import main; sys.exit(main(sys.argv[1:]))")
    p = subprocess.Popen([sys.executable, "-c", code, "sitl", "--n", "2", "--port-base", "0",
                          "--gcs-port", "0", "--api-port-base", "0", "--tracker-port", "0"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        first = p.stdout.readline()  # the table's first line: it is serving
        assert "uavbridge sitl" in first
        p.send_signal(signal.SIGINT)
        try:
            out, err = p.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            p.send_signal(signal.SIGUSR1)
            time.sleep(1.0)
            p.kill()
            out, err = p.communicate(timeout=10)
            raise AssertionError(f"no exit 30 s after Ctrl-C; stacks:\n{err[-4000:]}") from None
        assert p.returncode in (0, 130), err
        assert "Traceback" not in err
    finally:
        if p.poll() is None:
            p.kill()
            p.wait(5)
