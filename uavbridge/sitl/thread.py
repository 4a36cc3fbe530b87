"""Start the SITL in this process (a thread) on free loopback ports, for demo, harness runs and tests."""

from __future__ import annotations

import random
import socket
import threading

# The SITL streams to a client's port before the client binds it. A port from
# bind-to-0-then-close lies in the OS's ephemeral range, where the kernel may hand it to the
# next socket bound to port 0 in any process, which then hears this SITL's vehicles. So the
# ports are drawn from below every common ephemeral range (Linux 32768+, BSD, macOS and
# Windows 49152+); the tests give each parallel worker its own part (tests/conftest.py).
PORT_BAND = (20000, 32000)
_rng = random.SystemRandom()  # not the seedable global: two processes must not draw alike


def free_udp_port(span: int = 1) -> int:
    """The first of ``span`` consecutive loopback UDP ports, each free now, from PORT_BAND."""
    lo, hi = PORT_BAND
    for _ in range(200):
        base = _rng.randrange(lo, hi - span + 1)
        socks = []
        try:
            for i in range(span):
                socks.append(socket.socket(socket.AF_INET, socket.SOCK_DGRAM))
                socks[-1].bind(("127.0.0.1", base + i))
            return base
        except OSError:
            continue
        finally:
            for s in socks:
                s.close()
    raise OSError(f"no {span} free UDP port(s) in {lo}…{hi - 1}")


class SitlThread:
    """``with SitlThread(mission='s4', speedup=20) as st: fly(connect=st.connect)``."""

    def __init__(self, handshake_speedup: float | None = None, keep_truth: bool = False,
                 **options) -> None:
        """``handshake_speedup``: run at this speedup until :meth:`on_handover` (the bridge
        calls it when the policy takes control), then at ``speedup`` — so the wall time the
        handshake takes does not turn into many seconds of vehicle time. ``keep_truth``: log
        the true states for :meth:`truth_at`."""
        from uavbridge.sitl.options import SitlOptions
        from uavbridge.sitl.server import Sitl
        self.port = free_udp_port()
        opt = SitlOptions(**{"gcs_port": self.port, "api_port_base": 0, "local_port_base": 0,
                             "tracker_port": 0, "quiet": True, **options})
        self.speedup = opt.speedup
        if handshake_speedup is not None:
            opt.speedup = handshake_speedup
        self.sitl = Sitl(opt)
        if keep_truth:
            self.sitl.keep_truth()
        self.connect = f"udpin:127.0.0.1:{self.port}"
        self.stop = threading.Event()
        self.thread: threading.Thread | None = None

    def __enter__(self) -> SitlThread:
        self.sitl.open()
        self.thread = threading.Thread(target=self.sitl.run, args=(self.stop,), daemon=True,
                                       name="sitl")
        self.thread.start()
        if not self.sitl.started.wait(10):
            raise RuntimeError("SITL did not start")
        return self

    def on_handover(self) -> None:
        import time
        c = self.sitl.clock
        if c.speedup != self.speedup:  # re-anchor the pacing at the new rate, no time jump
            c.t0 = time.monotonic() - c.tick * c.dt / self.speedup
            c.speedup = self.speedup

    def truth_at(self, t: float):
        """(vehicles, targets) true states at vehicle time ``t`` s (``sitl/truth.py``), or None
        (not held, or not kept: ``keep_truth``)."""
        truth = self.sitl.truth
        return None if truth is None else truth.at(t)

    def __exit__(self, *exc) -> None:
        self.stop.set()
        if self.thread is not None:
            self.thread.join(5)
        self.sitl.close()
