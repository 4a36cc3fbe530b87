"""Fixtures: an in-process SITL on free loopback ports, optionally behind a lossy relay,
and a helper that flies the bridge against it. Everything started is stopped."""

from __future__ import annotations

import sys
import threading

import pytest

from uavbridge.sitl.thread import free_udp_port
from uavbridge.sitl.options import SitlOptions
from uavbridge.sitl.server import Sitl

sys.path.insert(0, str(__import__("pathlib").Path(__file__).parent))
from bridge_relay import Relay  # noqa: E402


@pytest.fixture(autouse=True)
def _switch():
    old = sys.getswitchinterval()
    sys.setswitchinterval(0.0005)  # SITL thread and bridge share the GIL
    yield
    sys.setswitchinterval(old)


@pytest.fixture
def sitl_env():
    started = []

    def start(relay: dict | None = None, **kw):
        bridge_port = free_udp_port()
        rl = None
        if relay is not None:
            rl = Relay(bridge_port, **relay)
            gcs = rl.port
        else:
            gcs = bridge_port
        # calm air unless a test asks (the realistic defaults draw wind and gusts)
        opt = SitlOptions(**{"n": 3, "mission": "s3", "speedup": 10.0, "gcs_port": gcs,
                             "api_port_base": 0, "local_port_base": 0, "tracker_port": 0,
                             "quiet": True, "wind": 0.0, "gusts": 0.0, **kw})
        sitl = Sitl(opt)
        sitl.open()
        if rl is not None:
            rl.attach([ep.addr for ep in sitl.endpoints], sitl.tracker.addr)
            rl.__enter__()
        stop = threading.Event()
        th = threading.Thread(target=sitl.run, args=(stop,), daemon=True)
        th.start()
        assert sitl.started.wait(10)
        started.append((sitl, stop, th, rl))
        return sitl, f"udpin:127.0.0.1:{bridge_port}", rl

    yield start
    for sitl, stop, th, rl in started:
        stop.set()
        th.join(5)
        assert not th.is_alive()
        sitl.close()
        if rl is not None:
            rl.__exit__(None, None, None)
