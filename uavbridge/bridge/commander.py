"""The flight's side of the links: telemetry into the fleet, a GCS heartbeat at 1 Hz,
commands sent and their COMMAND_ACKs awaited."""

from __future__ import annotations

import time

from pymavlink.dialects.v20 import ardupilotmega as mav

from uavbridge.bridge.fleet import Fleet
from uavbridge.bridge.link import Link
from uavbridge.errors import UserError


class FlightError(UserError):
    pass


def result_name(r: int):
    """A MAV_RESULT as its enum name (the number if unknown)."""
    return mav.enums["MAV_RESULT"][r].name if r in mav.enums["MAV_RESULT"] else r


class Commander:
    def __init__(self, n: int, fleet: Fleet, stop=None, timeout: float = 5.0) -> None:
        self.n, self.fleet, self.stop = n, fleet, stop
        self.timeout = timeout  # how long a command (or a download) waits for its answer
        self.link: Link | None = None
        self.log = None  # a FlightLog: drained while the links are idle
        self._last_hb = 0.0

    def pump(self, timeout: float) -> list:
        got = self.link.poll(timeout)
        for i, m, wall in got:
            self.fleet.ingest(i, m, wall)
        now = time.monotonic()
        if now - self._last_hb >= 1.0:
            self._last_hb = now
            self.link.heartbeat()
        if self.log is not None and self.log.pending and not got:
            self.log.drain(max_items=16)
        return got

    def wait(self, cond, timeout: float, what: str) -> None:
        end = time.monotonic() + timeout
        while not cond():
            if time.monotonic() > end:
                raise FlightError(f"timed out after {timeout:g}s waiting for {what}")
            self.check_stop()
            self.pump(0.02)

    def check_stop(self) -> None:
        if self.stop is not None and self.stop.is_set():
            raise KeyboardInterrupt

    def command_ack(self, i: int, cmd: int, *p, timeout: float = 3.0, tries: int = 3) -> int:
        for _ in range(tries):
            self.fleet.acks.clear()
            self.link.command(i, cmd, *p)
            end = time.monotonic() + timeout / tries
            while time.monotonic() < end:
                self.pump(0.01)
                for (v, c, r) in self.fleet.acks:
                    if v == i and c == cmd:
                        return r
        raise FlightError(f"vehicle {i + 1}: no COMMAND_ACK for command {cmd} within {timeout:g}s")

    def command_all(self, cmd: int, *p, what: str, timeout: float | None = None) -> None:
        """Send to every vehicle (retrying), wait for all ACKs (``timeout``, default
        :attr:`timeout`); a refusal is an error."""
        pending = set(range(self.n))
        res: dict[int, int] = {}
        end = time.monotonic() + (self.timeout if timeout is None else timeout)
        last_send = 0.0
        while pending:
            now = time.monotonic()
            if now > end:
                raise FlightError(f"{what}: no COMMAND_ACK from vehicle(s) "
                                  f"{', '.join(str(i + 1) for i in sorted(pending))}")
            if now - last_send > 0.5:
                for i in pending:
                    self.link.command(i, cmd, *p)
                last_send = now
            self.pump(0.01)
            for (v, c, r) in self.fleet.acks:
                if c == cmd and v in pending:
                    pending.discard(v)
                    res[v] = r
            self.fleet.acks.clear()
        bad = {i: r for i, r in res.items() if r != mav.MAV_RESULT_ACCEPTED}
        if bad:
            i, r = sorted(bad.items())[0]
            texts = [t for (v, _, t) in self.fleet.texts if v == i]
            why = f" ({texts[-1]})" if texts else ""
            raise FlightError(f"{what}: vehicle {i + 1} answered {result_name(r)}{why}")
