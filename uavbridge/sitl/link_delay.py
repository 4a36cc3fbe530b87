"""The link's delay on a client's setpoints, as the env draws it: a new heading/speed (or
velocity) setpoint acts ``SIM_SP_DELAY_MS`` plus a uniform ``0…SIM_SP_JITTER_MS`` after it
arrives, and the vehicle flies the one before until then.

The env models the same (``sim/env_vehicle.real_fly``: the episode's ``Q_SP_DELAY`` and
``Q_JITTER``, from the mission's ``sensors.setpoint_delay_ms`` and ``decision_jitter_ms``)
and the observation's lead predicts over it (``sim/obs_lead.py``), so without it a flight
over MAVLink met a world with no link delay where ``eval`` met 0–250 ms. The bridge's own
latency (and, free-running, the SITL's speedup) comes on top; set both parameters to 0 to fly
the real link alone. Only a client's setpoints wait: the autopilot's own navigation (AUTO,
loiter, return) is on board.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from uavbridge.sim.realism_params import Q_JITTER, Q_SP_DELAY
from uavbridge.sim.vehicle import S_ALT, S_PSI, S_V


class SetpointDelay:
    """Per vehicle, the setpoints in flight: (time they act, setpoint row)."""

    def __init__(self, q: np.ndarray, dt: float) -> None:
        self.q, self.dt = q, dt  # the fleet's realism rows (a view: PARAM_SETs show at once)
        n = q.shape[0]
        self.acting = np.zeros((n, 3))
        self.last = np.full((n, 3), np.nan)
        self.queue: list[deque] = [deque() for _ in range(n)]
        self.t = 0.0
        self.rng = np.random.default_rng(0)

    def reset(self, seed: tuple[int, ...], states: np.ndarray) -> None:
        """A new episode: nothing in flight, each vehicle acting on its own heading, speed
        and altitude (``states``, as the env's first decision); jitter draws from ``seed``."""
        self.t = 0.0
        self.last[:] = np.nan
        self.acting[:, 0], self.acting[:, 1] = states[:, S_PSI], states[:, S_V]
        self.acting[:, 2] = states[:, S_ALT]
        for qu in self.queue:
            qu.clear()
        self.rng = np.random.default_rng(seed)

    def __call__(self, sp: np.ndarray, client: np.ndarray) -> np.ndarray:
        """This tick's setpoints as the vehicles act on them; ``client``: those on a client's
        setpoint (the others act on ``sp`` at once). Advances the clock by one tick."""
        t, q, out = self.t, self.q, self.acting
        changed = client & ~(sp == self.last).all(axis=1)
        for i in range(sp.shape[0]):
            qu = self.queue[i]
            if not client[i]:
                out[i] = sp[i]
                self.last[i] = sp[i]
                qu.clear()
                continue
            if changed[i]:
                self.last[i] = sp[i]
                d = q[i, Q_SP_DELAY]
                if q[i, Q_JITTER] > 0.0:
                    d += self.rng.uniform(0.0, q[i, Q_JITTER])
                at = t + d if not qu else max(t + d, qu[-1][0])  # the link keeps their order
                qu.append((at, sp[i].copy()))
            while qu and qu[0][0] <= t + 1e-9:
                out[i] = qu.popleft()[1]
        self.t = t + self.dt
        return out
