"""sitl --live: a Foxglove WebSocket client receives every vehicle's LocationFix from the
SITL; a taken port is one line, exit 2."""

from __future__ import annotations

import sys
import threading
import time
from pathlib import Path

import pytest

pytest.importorskip("foxglove")
pytest.importorskip("websockets")

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bridge"))
from live_client import LiveClient, protobuf_doubles  # noqa: E402

from uavbridge.cli import main  # noqa: E402
from uavbridge.live import LiveServer  # noqa: E402
from uavbridge.mission import load_mission  # noqa: E402
from uavbridge.sitl.options import SitlOptions  # noqa: E402
from uavbridge.sitl.server import Sitl  # noqa: E402


def test_client_receives_vehicle_fixes():
    sitl = Sitl(SitlOptions(n=3, mission="s3", speedup=10.0, gcs_port=0, api_port_base=0,
                            local_port_base=0, tracker_port=0, quiet=True, live=0))
    sitl.open()
    stop = threading.Event()
    th = threading.Thread(target=sitl.run, args=(stop,), daemon=True)
    client = LiveClient(sitl.live_port, want=lambda t: t.endswith("/fix"), timeout=30)
    try:
        th.start()
        client.start()
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline and not all(
                len(client.messages.get(f"/vehicle/{i}/fix", [])) >= 5 for i in (1, 2, 3)):
            time.sleep(0.1)
    finally:
        client.stop.set()
        client.join(10)
        stop.set()
        th.join(10)
        sitl.close()
    assert client.error is None and not th.is_alive()
    origin = load_mission("s3").world.origin
    for i in (1, 2, 3):
        fixes = client.messages.get(f"/vehicle/{i}/fix", [])
        assert len(fixes) >= 5, {t: len(m) for t, m in client.messages.items()}
        f = protobuf_doubles(fixes[-1])
        assert abs(f[1] - origin.lat) < 0.02 and abs(f[2] - origin.lon) < 0.03 and f[3] > 0
    assert "/target/0/fix" in client.messages


def test_sitl_live_port_in_use_is_one_line_error(capsys):
    server = LiveServer(0)
    try:
        rc = main(["sitl", "--n", "1", "--port-base", "0", "--gcs-port", "0", "--api-port-base", "0",
                   "--tracker-port", "0", "--quiet", "--duration", "1", "--live", str(server.port)])
    finally:
        server.close()
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "--live" in err[0], err
