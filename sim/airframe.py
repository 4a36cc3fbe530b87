"""The kinematic realistic airframe: flies the demands of ``guidance.guide`` at a fixed
physics step ``Q_H`` (≥ 50 Hz, independent of decision and telemetry rates).

- Bank follows its demand first-order with ``Q_ROLL_TAU`` (ArduPlane ``RLL2SRV_TCONST``),
  its rate capped at ``Q_ROLL_RMAX`` (``RLL2SRV_RMAX``, 0 = none).
- Heading turns at the coordinated-turn rate of the actual bank, ``g·tan φ / V_air``.
- Airspeed follows its demand first-order with ``Q_V_TAU`` (TECS-like), within ``Q_AMAX``.
- Altitude follows its demand first-order with ``Q_ALT_TAU``, within the climb-rate limit.
- Ground velocity = air velocity + the wind (``wind.py``).

The first-order steps are exact for a held demand (``1 − e^(−h/τ)``), so the response at
any multiple of ``h`` does not depend on the physics rate.

State row (float64, ``AF_DIM``): the first six columns are ``sim/vehicle.py``'s layout (so
code that reads vehicle states reads these unchanged) — ``ψ`` is the air heading (where
the nose points), ``v`` the airspeed, ``w`` the yaw rate — then bank, ground velocity and
climb rate.
"""

from __future__ import annotations

import math

import numpy as np

from uavbridge.sim.jit import jit
from uavbridge.sim.realism_params import (
    Q_ALT_TAU,
    Q_AMAX,
    Q_CLIMB,
    Q_G,
    Q_H,
    Q_ROLL_RMAX,
    Q_ROLL_TAU,
    Q_V_TAU,
)
from uavbridge.sim.vehicle import S_ALT, S_PSI, S_V, S_W, S_X, S_Y, STATE_DIM, wrap_angle

A_PHI = STATE_DIM        # bank, rad, positive right wing down
A_VGX = STATE_DIM + 1    # ground velocity east, u/s
A_VGY = STATE_DIM + 2    # ground velocity north, u/s
A_VZ = STATE_DIM + 3     # climb rate, m/s
AF_DIM = STATE_DIM + 4


@jit(inline="always")
def _first_order(x, target, frac, step_max):
    """``x`` one step toward ``target``, ``frac`` of the way (``1 − e^(−h/τ)``), the change
    capped at ``step_max`` (≤ 0: uncapped)."""
    d = (target - x) * frac
    if step_max > 0.0:
        d = min(max(d, -step_max), step_max)
    return x + d


@jit(inline="always")
def airframe_gains(q):
    """The row's per-step constants: ``1 − e^(−h/τ)`` of the bank, airspeed and height lags.
    A loop flying many steps of one row computes them once (``airframe_advance``): three
    ``exp`` a step were a third of the realistic env's physics time."""
    h = q[Q_H]
    return (1.0 - math.exp(-h / q[Q_ROLL_TAU]), 1.0 - math.exp(-h / q[Q_V_TAU]),
            1.0 - math.exp(-h / q[Q_ALT_TAU]))


@jit(inline="always")
def airframe_step(s, bank_d, v_d, alt_d, wind_e, wind_n, q):
    """Advance one vehicle's row ``s`` by one physics step toward the demands; the wind
    (u/s, east / north) is the one felt during the step."""
    airframe_advance(s, bank_d, v_d, alt_d, wind_e, wind_n, q, airframe_gains(q))


@jit(inline="always")
def airframe_advance(s, bank_d, v_d, alt_d, wind_e, wind_n, q, gains):
    """:func:`airframe_step` with the row's :func:`airframe_gains` given."""
    h = q[Q_H]
    k_roll, k_v, k_alt = gains
    phi0, v0 = s[A_PHI], s[S_V]
    phi1 = _first_order(phi0, bank_d, k_roll, q[Q_ROLL_RMAX] * h)
    v1 = _first_order(v0, v_d, k_v, q[Q_AMAX] * h)
    vm = max(0.5 * (v0 + v1), 1e-9)
    # a right bank turns clockwise: ψ (counter-clockwise) decreases
    w = -q[Q_G] * math.tan(0.5 * (phi0 + phi1)) / vm
    psi_m = s[S_PSI] + 0.5 * w * h
    s[S_X] += (vm * math.cos(psi_m) + wind_e) * h
    s[S_Y] += (vm * math.sin(psi_m) + wind_n) * h
    psi1 = wrap_angle(s[S_PSI] + w * h)
    s[S_PSI] = psi1
    s[S_V] = v1
    s[S_W] = w
    s[A_PHI] = phi1
    s[A_VGX] = v1 * math.cos(psi1) + wind_e
    s[A_VGY] = v1 * math.sin(psi1) + wind_n
    alt1 = _first_order(s[S_ALT], alt_d, k_alt, q[Q_CLIMB] * h)
    s[A_VZ] = (alt1 - s[S_ALT]) / h
    s[S_ALT] = alt1


@jit(inline="always")
def ground_track(s):
    """``(course, groundspeed)`` of a row: the direction and size of its ground velocity
    (the heading where it barely moves over ground)."""
    vg = math.sqrt(s[A_VGX] * s[A_VGX] + s[A_VGY] * s[A_VGY])
    if vg < 1e-9:
        return s[S_PSI], vg
    return math.atan2(s[A_VGY], s[A_VGX]), vg


@jit
def airframe_reset(s, x, y, alt, psi, v, wind_e, wind_n):
    """Level flight at heading ``psi`` and airspeed ``v`` (u/s) in the given wind."""
    for d in range(s.shape[0]):
        s[d] = 0.0
    s[S_X], s[S_Y], s[S_ALT], s[S_PSI], s[S_V] = x, y, alt, psi, v
    s[A_VGX] = v * math.cos(psi) + wind_e
    s[A_VGY] = v * math.sin(psi) + wind_n


def new_airframe_state(n: int) -> np.ndarray:
    return np.zeros((n, AF_DIM))
