"""Fixtures: a SITL in a thread on ephemeral loopback ports, and a pymavlink GCS client."""

from __future__ import annotations

import threading

import pytest

from sitl_client import Gcs
from uavbridge.sitl.options import SitlOptions
from uavbridge.sitl.server import Sitl


@pytest.fixture
def sitl_factory():
    """``start(**options) -> (sitl, gcs)``; everything started is stopped at teardown."""
    started = []

    def start(key: bytes | None = None, gcs_key: bytes | None = None, **kw):
        gcs = Gcs(key=gcs_key)
        # calm air unless a test asks: the realistic defaults draw wind and gusts per
        # episode (tests/sitl/test_sitl_realism.py flies them)
        opt = SitlOptions(**{"n": 2, "speedup": 5.0, "gcs_port": gcs.port, "api_port_base": 0,
                             "local_port_base": 0, "tracker_port": 0, "signing_key": key,
                             "wind": 0.0, "gusts": 0.0, **kw})
        sitl = Sitl(opt)
        sitl.open()
        gcs.sitl = sitl
        stop = threading.Event()
        th = threading.Thread(target=sitl.run, args=(stop,), daemon=True)
        th.start()
        started.append((sitl, gcs, stop, th))
        assert sitl.started.wait(10)
        return sitl, gcs

    yield start
    for sitl, gcs, stop, th in started:
        stop.set()
        th.join(5)
        assert not th.is_alive()
        sitl.close()
        gcs.close()
