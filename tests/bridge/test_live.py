"""fly --live: a Foxglove WebSocket client receives the flight's LocationFix messages while
it flies; a stalled client does not hold the flight up; a taken port is one line, exit 2."""

from __future__ import annotations

import pytest

pytest.importorskip("foxglove")
pytest.importorskip("websockets")

from bridge_helpers import fly  # noqa: E402
from live_client import LiveClient  # noqa: E402

from uavbridge.bridge.live import LiveLog, LiveServer  # noqa: E402
from uavbridge.cli import main  # noqa: E402
from uavbridge.mission import load_mission  # noqa: E402


def test_client_receives_location_fixes_while_flying(sitl_env):
    sitl, connect, _ = sitl_env(speedup=10.0)
    server = LiveServer(0)
    log = LiveLog(server, mission=load_mission("s3"))  # channels advertised from the start
    client = LiveClient(server.port, want=lambda t: t.endswith("/fix") or t == "/scene")
    client.start()
    assert client.ready.wait(30), client.error
    try:
        r = fly(connect, log=log, max_steps=40)
        client.stop.set()
        client.join(10)
    finally:
        server.close()
    assert client.error is None and not client.is_alive()
    fixes = client.messages.get("/vehicle/1/fix", [])
    assert r["steps"] >= 1 and len(fixes) >= r["steps"] // 2, (r["steps"], {
        t: len(m) for t, m in client.messages.items()}, client.subscribed)
    origin = load_mission("s3").world.origin
    f = fixes[-1]  # within a kilometre or so of the mission's origin
    assert abs(f["latitude"] - origin.lat) < 0.02 and abs(f["longitude"] - origin.lon) < 0.03
    assert "altitude" in f and "timestamp" in f
    assert {"/vehicle/2/fix", "/vehicle/3/fix", "/scene"} <= set(client.messages)


def test_stalled_client_does_not_stop_the_flight(sitl_env):
    sitl, connect, _ = sitl_env(speedup=10.0)
    server = LiveServer(0)
    log = LiveLog(server, mission=load_mission("s3"))
    stalled = LiveClient(server.port, stall_after=6)  # subscribes, then never reads
    stalled.start()
    assert stalled.ready.wait(30), stalled.error
    try:
        r = fly(connect, log=log, max_steps=60)
        got_stalled = stalled.stalled.is_set()
    finally:
        stalled.stop.set()
        stalled.join(10)
        server.close()
    assert stalled.error is None and got_stalled
    assert r["steps"] == 60 or r["outcome"] in ("success", "collision", "out_of_bounds")
    assert r["latency_ms"]["n"] == r["steps"]


def test_live_port_in_use_is_one_line_error(capsys):
    server = LiveServer(0)
    try:
        rc = main(["fly", "--mission", "s3", "--live", str(server.port),
                   "--connect", "udpin:127.0.0.1:1", "--heartbeat-timeout", "0.5"])
    finally:
        server.close()
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "--live" in err[0] and str(server.port) in err[0]
