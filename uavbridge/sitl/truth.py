"""The true vehicle and target states of the last seconds, by tick: what the env judges a
step on (hazards and the formation on the true state, ``sim/kernels._step_env``).

A client over MAVLink sees telemetry only — positions a GPS latency old, with the fix's
noise — and judging the formation from it fails episodes the vehicles held (the ring's
bands are a few metres wide). A harness flying an in-process SITL
(``bench/reality_gap.py``) judges each decision on the truth here instead, so a flight's
outcome means what ``eval``'s means.
"""

from __future__ import annotations

import numpy as np

from uavbridge.sim.vehicle import STATE_DIM


class TruthLog:
    def __init__(self, n: int, n_targets: int, dt: float, seconds: float = 4.0) -> None:
        self.dt = dt
        k = int(round(seconds / dt)) + 1
        self.ticks = np.full(k, -1, np.int64)
        self.uav = np.zeros((k, n, STATE_DIM))
        self.tgt = np.zeros((k, n_targets, STATE_DIM))

    def record(self, tick: int, uav: np.ndarray, tgt: np.ndarray) -> None:
        """The states at sim time ``tick · dt``."""
        k = tick % len(self.ticks)
        self.uav[k] = uav[:, :STATE_DIM]
        self.tgt[k, : len(tgt)] = tgt[:, :STATE_DIM]
        self.ticks[k] = tick

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray] | None:
        """(vehicles, targets) at sim time ``t`` s (the nearest tick), or None when that tick
        is not held (too old, or not flown yet)."""
        tick = int(round(t / self.dt))
        k = tick % len(self.ticks)
        if self.ticks[k] != tick:
            return None
        uav, tgt = self.uav[k].copy(), self.tgt[k].copy()
        return (uav, tgt) if self.ticks[k] == tick else None  # not overwritten meanwhile
