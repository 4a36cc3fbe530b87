"""Wind: a mean wind plus Dryden gusts, one gust state per vehicle.

The mean wind is the mission's ``world.wind`` draw (``Q_WIND_E``/``Q_WIND_N``, from the
meteorological direction: where the wind blows *from*, clockwise from north).

Gusts follow the Dryden turbulence model of MIL-F-8785C (*Flying Qualities of Piloted
Airplanes*, 1980, §3.7) in the low-altitude form of MIL-HDBK-1797 (1997, Appendix A): the
turbulence axes are aligned with the mean wind, σ_u = σ_v = the mission's gust intensity,
scale lengths ``L_u = 2·L_v`` from the height (``realism_params.dryden_scales``), and the
spectra (with ``T = L/V``, V the airspeed — a frozen field flown through)

    H_u(s) = σ_u·√(2L_u/πV) · 1/(1 + T_u·s)
    H_v(s) = σ_v·√(2L_v/πV) · (1 + 2√3·T_v·s)/(1 + 2T_v·s)²   (1797's 2L_v form)

realised with ``T_v' = 2·L_v/V`` as

    x1 = Gauss–Markov(T_v'), x2 = x1 filtered by 1/(1 + T_v'·s),
    v = σ_v · (√3·x1 + (1 − √3)·x2) / √2

— the unit-variance first-order stage is exact for any step (``a = e^(−h/T)``), and the
output's variance is σ_v² (√2: the variance of ``√3·x1 + (1−√3)·x2`` is 2). The white
noise is seeded (``noise.gauss``), so a vehicle's gusts replay from the episode's seed.
Vertical gusts are not modelled: the vehicle holds its altitude.
"""

from __future__ import annotations

import math

import numpy as np

from uavbridge.sim.jit import jit
from uavbridge.sim.noise import gauss
from uavbridge.sim.realism_params import (
    Q_GUST_LU,
    Q_GUST_LV,
    Q_GUST_SIG,
    Q_H,
    Q_WIND_DIR,
    Q_WIND_E,
    Q_WIND_N,
)

# Wind state row of one vehicle.
WS_GU, WS_GV1, WS_GV2 = 0, 1, 2  # unit-variance gust filter states
WS_E, WS_N = 3, 4                # the wind the vehicle feels now (mean + gust), u/s
WS_DIM = 5

_SQRT3 = math.sqrt(3.0)


@jit(inline="always")
def _total(ws, q):
    sig = q[Q_GUST_SIG]
    gu = sig * ws[WS_GU]
    gv = sig * (_SQRT3 * ws[WS_GV1] + (1.0 - _SQRT3) * ws[WS_GV2]) * (1.0 / math.sqrt(2.0))
    # longitudinal along the way the mean wind blows, lateral 90° to its left
    ce, cn = -math.sin(q[Q_WIND_DIR]), -math.cos(q[Q_WIND_DIR])
    ws[WS_E] = q[Q_WIND_E] + gu * ce - gv * cn
    ws[WS_N] = q[Q_WIND_N] + gu * cn + gv * ce


@jit(inline="always")
def wind_reset_one(ws, q, key):
    """Start the gust filters in their stationary distribution (counters 0, 1, 2)."""
    z1, z2 = gauss(key, 0), gauss(key, 1)
    ws[WS_GU] = gauss(key, 2)
    ws[WS_GV1] = z1
    ws[WS_GV2] = 0.5 * z1 + 0.5 * z2  # var ½, cov(x1, x2) = ½: the stationary pair
    _total(ws, q)


@jit(inline="always")
def wind_step_one(ws, q, v_air, key, tick):
    """Advance one vehicle's gusts by one physics step at airspeed ``v_air`` (u/s);
    ``tick`` ≥ 1 numbers the step (its noise counters)."""
    wind_advance(ws, q, v_air, key, tick, q[Q_H])


@jit(inline="always")
def wind_advance(ws, q, v_air, key, tick, h):
    """:func:`wind_step_one` over a step of ``h`` seconds. The Gauss–Markov stages are
    exact for any ``h``; the second lateral stage is first-order in ``v·h / 2L_v``, which
    stays below 0.1 over an env decision (L_v ≥ 100 m at cruise heights)."""
    v = max(v_air, 1e-6)
    au = math.exp(-v * h / q[Q_GUST_LU])
    av = math.exp(-v * h / (2.0 * q[Q_GUST_LV]))
    x1 = ws[WS_GV1]
    ws[WS_GU] = au * ws[WS_GU] + math.sqrt(1.0 - au * au) * gauss(key, 2 * tick + 1)
    ws[WS_GV1] = av * x1 + math.sqrt(1.0 - av * av) * gauss(key, 2 * tick + 2)
    ws[WS_GV2] = av * ws[WS_GV2] + (1.0 - av) * x1
    _total(ws, q)


@jit
def wind_reset_batch(WS, Q, keys):
    for i in range(WS.shape[0]):
        wind_reset_one(WS[i], Q[i], keys[i])


@jit
def wind_step_batch(WS, Q, v_air, keys, tick):
    """``WS[N, WS_DIM]``, ``Q[N, Q_DIM]``, ``v_air[N]``, ``keys[N]`` (uint64)."""
    for i in range(WS.shape[0]):
        wind_step_one(WS[i], Q[i], v_air[i], keys[i], tick)


def new_wind_state(n: int) -> np.ndarray:
    return np.zeros((n, WS_DIM))
