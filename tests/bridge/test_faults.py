"""Faults: a lost vehicle, a lossy link, a killed bridge, signing."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time

import pytest
from bridge_helpers import fly

from uavbridge.bridge.controller import FlightError
from uavbridge.bridge.mcaplog import read
from uavbridge.mavlink.modes import Mode


def test_lost_vehicle_is_masked_and_the_others_fly_on(sitl_env, tmp_path):
    sitl, connect, relay = sitl_env(relay={}, start="air")
    done = threading.Event()

    def mute():  # vehicle 2 goes silent soon after the policy took over
        while not done.is_set() and not all(ap.mode is Mode.GUIDED for ap in sitl.aps):
            time.sleep(0.01)
        done.wait(0.3)
        relay.muted.add(1)
    t = threading.Thread(target=mute, daemon=True)
    t.start()
    from uavbridge.bridge.mcaplog import FlightLog
    log = FlightLog(str(tmp_path / "f.mcap"))
    try:
        # 1.5 s of silence marks a link lost: a busy 2-core host can hold a live vehicle's
        # telemetry back 0.5 s, which then reads as three lost links instead of one.
        # end_on_outcome=False: fly all 60 steps, so an early collision or exit (the
        # field's business) cannot end the flight before the loss is seen
        r = fly(connect, max_steps=60, log=log, lost_after_s=1.5, end_on_outcome=False)
    finally:
        done.set()
        t.join(5)
        log.close()
    assert r["lost"] == [2] and r["links"][1]["lost"], (r["outcome"], r["steps"], r["wall_s"], relay.muted)
    assert r["outcome"] in ("timeout", "collision", "out_of_bounds"), r["outcome"]
    assert r["steps"] == 60, (r["outcome"], r["steps"])  # flew on to the end
    assert any("vehicle 2 lost" in n for n in r["notes"])
    steps = [d for tp, _, d in read(str(tmp_path / "f.mcap"), {"/bridge/step"})]
    after = [s for s in steps if not s["uav_ok"][1]]
    assert after, "vehicle 2 never masked"
    from uavbridge.sim.obs_spec import UAV_OFF, UAV_W
    for s in after:
        assert s["obs"][1] == [0.0] * len(s["obs"][1])  # its own row is empty
        for i in (0, 2):  # nobody sees it: at most one neighbour present (of 2 others)
            present = [s["obs"][i][UAV_OFF + q * UAV_W] for q in range(4)]
            assert sum(present) == 1.0
    assert after[-1]["k"] >= steps[-1]["k"] - 1  # the others flew on to the end


def test_lossy_link_still_completes(sitl_env):
    # real time: 100 ms of wall-clock jitter is 100 ms of vehicle time (at 5x it would be 0.5 s)
    sitl, connect, relay = sitl_env(relay={"loss": 0.2, "jitter_s": 0.1, "seed": 1}, start="air",
                                    speedup=1.0)
    # end_on_outcome=False: fly all 24 steps whatever the episode does. The vehicles loiter
    # at their spawn points, near the south bound, until the hand-over; how the episode
    # ends is the field's business, this test is about the link.
    r = fly(connect, max_steps=24, end_on_outcome=False)
    assert relay.dropped > 100
    assert not r["lost"] and not any(link["lost"] for link in r["links"]), r["notes"]
    assert r["steps"] == 24, (r["outcome"], r["steps"])
    # the hand-back command got through the lossy link too (acknowledged, or retried until it was)
    assert all(ap.mode is Mode.LOITER for ap in sitl.aps), [ap.mode for ap in sitl.aps]
    assert not any("LOITER" in n for n in r["notes"]), r["notes"]


@pytest.mark.parametrize("profile", ["px4", "ardupilot"])
def test_killed_bridge_leaves_vehicles_loitering(sitl_env, tmp_path, profile):
    """PX4: the offboard setpoint-timeout failsafe → LOITER (HOLD). ArduPilot: GUIDED
    heading/speed commands stop → LOITER after GUID_TIMEOUT (3 s), and the GCS-heartbeat
    failsafe (5 s; FS_GCS_ENABL 1, FS_LONG_ACTN 1 set here) then sends them home (RTL) — which one a vehicle shows first depends on
    when it last heard the bridge's heartbeat, so only the final mode is asserted."""
    # from the ground: a bridge started seconds after an airborne SITL would find its loitering
    # vehicles near (or past) the south bound already
    sitl, connect, _ = sitl_env(speedup=5.0, profile=profile)
    if profile == "ardupilot":  # ArduPlane ships the GCS failsafe off, its action Continue
        for ap in sitl.aps:
            ap.params.set_key("fs_gcs_enable", 1)
            ap.params.set_key("fs_long_action", 1)  # RTL
    path = tmp_path / "f.mcap"
    flying = Mode.OFFBOARD if profile == "px4" else Mode.GUIDED
    after = Mode.LOITER if profile == "px4" else Mode.RTL
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    p = subprocess.Popen([sys.executable, "-m", "uavbridge.cli", "fly", "--mission", "s3",
                          "--connect", connect, "--log", str(path)],
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env)
    try:
        end = time.monotonic() + 60
        while time.monotonic() < end and not all(ap.mode is flying for ap in sitl.aps):
            assert p.poll() is None, p.stderr.read().decode()
            time.sleep(0.05)
        assert all(ap.mode is flying for ap in sitl.aps)
        time.sleep(1.5)  # flying under the policy
        assert p.poll() is None
        kill_unix = time.time()
        os.kill(p.pid, signal.SIGKILL)
        p.wait(5)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait(5)
        p.stderr.close()
    end = time.monotonic() + 10
    while time.monotonic() < end and not all(ap.mode is after for ap in sitl.aps):
        time.sleep(0.05)
    assert all(ap.mode is after for ap in sitl.aps), [ap.mode for ap in sitl.aps]
    recs = list(read(str(path)))
    steps = [d for t, _, d in recs if t == "/bridge/step"]
    assert len(steps) > 5
    last_ns = max(ts for _, ts, _ in recs)
    assert kill_unix - last_ns * 1e-9 < 1.0  # at most ~1 s lost


KEY = bytes(range(32))


def test_signing_end_to_end(sitl_env):
    sitl, connect, _ = sitl_env(start="air", signing_key=KEY)
    # The vehicles spawn loitering near the s3 bound, so whether one is past it at the
    # hand-over depends on wall timing: fly all 5 decisions whatever the step's outcome.
    r = fly(connect, max_steps=5, signing_key=KEY, end_on_outcome=False)
    assert r["steps"] == 5, (r["outcome"], r["notes"])
    assert sitl.counters["rx_unsigned_rejected"] == 0 and sitl.counters["rx_bad_signature"] == 0
    assert sitl.counters["rx_frames"] > 0


def test_unsigned_bridge_is_refused(sitl_env):
    sitl, connect, _ = sitl_env(start="air", signing_key=KEY)
    # nothing it sends is answered: each wait for an answer runs to its (shortened) timeout
    with pytest.raises(FlightError, match="COMMAND_ACK"):
        fly(connect, max_steps=5, command_timeout_s=1.0)
    assert sitl.counters["rx_unsigned_rejected"] > 0
