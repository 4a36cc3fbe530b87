"""The fixed-step sim clock and its pacing against the wall clock."""

from __future__ import annotations

import time


class SimClock:
    """Tick k covers sim time [k·dt, (k+1)·dt). Tick k is due at wall ``t0 + k·dt/speedup``.

    When the loop falls behind by more than ``max_lag`` wall seconds it re-anchors instead
    of sprinting to catch up (counted in ``lag_resets``), so a stall never turns into a
    burst of fast-forwarded physics.
    """

    def __init__(self, tick_hz: float, speedup: float, max_lag: float = 0.5) -> None:
        self.dt = 1.0 / tick_hz
        self.speedup = speedup
        self.max_lag = max_lag
        self.tick = 0
        self.t0 = time.monotonic()
        self.lag_resets = 0

    @property
    def sim_time(self) -> float:
        return self.tick * self.dt

    @property
    def time_boot_ms(self) -> int:
        return int(self.tick * self.dt * 1000 + 0.5)

    def wait_s(self, now: float) -> float:
        """Wall seconds until the next tick is due (≤ 0: due now)."""
        due = self.t0 + self.tick * self.dt / self.speedup
        lag = now - due
        if lag > self.max_lag:
            self.t0 += lag
            self.lag_resets += 1
            return 0.0
        return -lag
