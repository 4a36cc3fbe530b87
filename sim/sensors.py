"""What the autopilot senses of its own state: telemetry is built from this, not the truth.

Each physics step the true airframe row goes into a per-vehicle ring buffer. Every
``Q_GPS_EVERY`` steps (phases staggered by vehicle) a GPS fix arrives: position and ground
velocity of ``Q_GPS_LAG_TICKS`` steps ago (the latency), plus Gaussian noise, held until
the next fix. Altitude (baro), heading, bank and airspeed are read every step from the
current state plus their noise (the AHRS is fast). The sensed row has the airframe's
layout (``airframe.AF_DIM``), so whatever reads a true row reads a sensed one.

Latency is quantized to the physics step (20 ms at 50 Hz).
"""

from __future__ import annotations

import numpy as np

from uavbridge.sim.airframe import A_PHI, A_VGX, A_VGY, AF_DIM
from uavbridge.sim.jit import jit
from uavbridge.sim.noise import gauss
from uavbridge.sim.realism_params import (
    Q_ALT_NOISE,
    Q_ATT_NOISE,
    Q_GPS_EVERY,
    Q_GPS_LAG_TICKS,
    Q_GPS_NOISE,
    Q_HDG_NOISE,
    Q_VEL_NOISE,
)
from uavbridge.sim.vehicle import S_ALT, S_PSI, S_X, S_Y, wrap_angle

_NOISE_PER_TICK = 8  # noise counters one vehicle uses per step


@jit(inline="always")
def sense_reset_one(hist, sensed, s):
    """Every slot of the ring buffer and the sensed row start at the true row ``s``."""
    for k in range(hist.shape[0]):
        for d in range(s.shape[0]):
            hist[k, d] = s[d]
    for d in range(s.shape[0]):
        sensed[d] = s[d]


@jit(inline="always")
def sense_one(hist, sensed, s, q, key, tick, phase):
    """Record the true row ``s`` of step ``tick`` and update the sensed row."""
    K = hist.shape[0]
    slot = tick % K
    for d in range(s.shape[0]):
        hist[slot, d] = s[d]
    c = tick * _NOISE_PER_TICK
    every = max(int(q[Q_GPS_EVERY]), 1)
    if (tick + phase) % every == 0:
        lag = min(int(q[Q_GPS_LAG_TICKS]), K - 1)
        src = hist[(tick - lag) % K]
        sensed[S_X] = src[S_X] + q[Q_GPS_NOISE] * gauss(key, c)
        sensed[S_Y] = src[S_Y] + q[Q_GPS_NOISE] * gauss(key, c + 1)
        sensed[A_VGX] = src[A_VGX] + q[Q_VEL_NOISE] * gauss(key, c + 2)
        sensed[A_VGY] = src[A_VGY] + q[Q_VEL_NOISE] * gauss(key, c + 3)
    for d in range(s.shape[0]):  # fast sensors: the current state
        if d != S_X and d != S_Y and d != A_VGX and d != A_VGY:
            sensed[d] = s[d]
    sensed[S_ALT] += q[Q_ALT_NOISE] * gauss(key, c + 4)
    sensed[S_PSI] = wrap_angle(sensed[S_PSI] + q[Q_HDG_NOISE] * gauss(key, c + 5))
    sensed[A_PHI] += q[Q_ATT_NOISE] * gauss(key, c + 6)


@jit
def sense_reset_batch(hist, sensed, st):
    for i in range(st.shape[0]):
        sense_reset_one(hist[i], sensed[i], st[i])


@jit
def sense_batch(hist, sensed, st, Q, keys, tick):
    """``hist[N, K, AF_DIM]`` ring buffers, ``sensed``/``st`` ``[N, AF_DIM]``; vehicle ``i``'s
    fixes are staggered by ``i`` steps."""
    for i in range(st.shape[0]):
        sense_one(hist[i], sensed[i], st[i], Q[i], keys[i], tick, i)


def new_sensor_state(n: int, max_lag_ticks: int) -> tuple[np.ndarray, np.ndarray]:
    """``(hist, sensed)`` for ``n`` vehicles whose latency is at most ``max_lag_ticks``."""
    return np.zeros((n, max_lag_ticks + 1, AF_DIM)), np.zeros((n, AF_DIM))
