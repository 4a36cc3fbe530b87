"""Lockstep (SITL only: MAV_CMD_USER_2, docs/sitl.md): sim time runs to a granted tick and
stands there — telemetry, physics, targets — until the next grant, while inbound traffic
is still served (ACKs, modes, setpoints)."""

from __future__ import annotations

import time
from collections import Counter

from pymavlink.dialects.v20 import ardupilotmega as mav

from uavbridge.sitl.autopilot import Autopilot
from uavbridge.sitl.clock import SimClock
from uavbridge.sitl.outbound import Outbound

TIMEOUT_S = 5.0  # a hold without a new grant ends after this (wall s)


class Lockstep:
    def __init__(self, clock: SimClock, counters: Counter, aps: list[Autopilot], out: Outbound) -> None:
        self.clock, self.counters, self.aps, self.out = clock, counters, aps, out
        self.hold_tick: int | None = None  # sim time stands at this tick
        self._hold_wall: float | None = None  # wall time the current hold began
        self._snap_tick = -1

    def grant(self, until_ms: int) -> int:
        """Run until vehicle time ``until_ms`` (0 or the past: hold at the current tick), then
        hold; → the hold time (ms)."""
        c = self.clock
        tick = max(c.tick, int(round(until_ms * 1e-3 / c.dt))) if until_ms else c.tick
        if self.hold_tick is not None and tick > self.hold_tick and self.held_now():
            self.release()
        self.hold_tick = tick
        return int(round(tick * c.dt * 1000))

    def off(self, why: str) -> None:
        self.end()
        self.counters[f"lockstep_off_{why}"] += 1

    def end(self) -> None:
        """Free-run again (a scenario reset ends the last episode's lockstep)."""
        if self.held_now():
            self.release()
        self.hold_tick = None

    def held_now(self) -> bool:
        return self.hold_tick is not None and self.clock.tick >= self.hold_tick

    def release(self) -> None:
        """Leave a hold: re-anchor the pacing at the current tick (no sprint to catch up)."""
        c = self.clock
        c.t0 = time.monotonic() - c.tick * c.dt / c.speedup
        self._hold_wall = None

    def held(self, wall: float) -> bool:
        """Is sim time standing at the granted tick? Sends the snapshot (every vehicle's
        position and attitude and every target, all of this tick) on arrival."""
        if not self.held_now():
            return False
        if self._hold_wall is None:
            self._hold_wall = wall
        tick = self.clock.tick
        if self._snap_tick != tick:
            self._snap_tick = tick
            self.out.snapshot(tick)
        if wall - self._hold_wall > TIMEOUT_S:
            for ap in self.aps:
                ap.say(mav.MAV_SEVERITY_WARNING, "Lockstep: no grant, free-running")
            self.out.announce()
            self.off("timeout")
            return False
        return True
