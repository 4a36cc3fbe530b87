"""The vehicle models: fixed-wing-like kinematics after the paper's Eq. 5–6
(:func:`step_one`), and the holonomic point mass of the paper's MPE world
(:func:`step_point_mass`, ``uav.model: point_mass``); :func:`step_vehicle` picks one.

Stepped by the training env (batched over envs × vehicles, inside the compiled env
kernel) and by the SITL (one batch of N vehicles per tick) — the same function.

State of one vehicle, a float64 row of ``STATE_DIM``:
    x, y     position, env units (x east, y north)
    alt      altitude above the mission origin, metres (the env holds it at cruise)
    psi      heading, rad, 0 = +x (east), counter-clockwise positive
    v        horizontal airspeed, env units / s, kept in [min_speed, max_speed]
    w        yaw rate of the last step, rad/s (gives the bank angle for telemetry)

Setpoint (what a real autopilot accepts in guided/offboard mode): heading, speed and
altitude. Speed changes at most ``max_accel``; heading at most ``max_turn_rate`` and, when a
bank limit is set, at most ``g·tan(bank)/v`` (a coordinated turn). A fixed wing with
``min_speed > 0`` cannot hover: with no new setpoint it keeps flying its last one.

The policy action is a commanded horizontal velocity vector ``a ∈ [-1, 1]²``:
direction = commanded heading, ``|a|`` (clipped to 1) maps linearly onto
``[min_speed, max_speed]``. :func:`action_to_setpoint` is that mapping, used by env and
bridge alike, so "the bridge sends what the policy outputs" holds by construction.

A point mass takes the same setpoint as a commanded velocity (heading = its direction,
speed = its length, ``min_speed`` 0): its velocity vector moves toward it by at most
``max_accel·dt`` per step, with no turn-rate limit. Its heading is the direction of its
velocity (kept while it stands still), so the observation layout is the fixed wing's.
"""

from __future__ import annotations

import math

import numpy as np
from uavbridge.sim.jit import jit

from uavbridge.mission import Limits

S_X, S_Y, S_ALT, S_PSI, S_V, S_W = range(6)
STATE_DIM = 6

# Packed limits (a float64 array, so compiled kernels take them as one argument).
L_VMIN, L_VMAX, L_AMAX, L_WMAX, L_TANBANK, L_G, L_CLIMB, L_MODEL = range(8)
LIMITS_DIM = 8
MODEL_FIXED_WING, MODEL_POINT_MASS = 0.0, 1.0
VEHICLE_MODELS = {"fixed_wing": MODEL_FIXED_WING, "point_mass": MODEL_POINT_MASS}

ACTION_DIM = 2
G = 9.80665
_DEADZONE = 1e-3  # |a| below this: hold the current heading (direction undefined)


def pack_limits(lim: Limits, metres_per_unit: float) -> np.ndarray:
    out = np.zeros(LIMITS_DIM)
    out[L_VMIN] = lim.min_speed
    out[L_VMAX] = lim.max_speed
    out[L_AMAX] = lim.max_accel
    out[L_WMAX] = math.radians(lim.max_turn_rate_deg)
    out[L_TANBANK] = math.tan(math.radians(lim.max_bank_deg))
    out[L_G] = G / metres_per_unit  # gravity in env units / s²
    out[L_CLIMB] = lim.max_climb_rate
    out[L_MODEL] = VEHICLE_MODELS[getattr(lim, "model", "fixed_wing")]  # targets: fixed wing
    return out


@jit(inline="always")
def wrap_angle(a: float) -> float:
    """Wrap to [-π, π)."""
    return a - 2.0 * math.pi * math.floor((a + math.pi) * (0.5 / math.pi))


@jit(inline="always")
def norm2(x: float, y: float) -> float:
    """|(x, y)|; plain sqrt — math.hypot's overflow care costs 5× and is never needed here."""
    return math.sqrt(x * x + y * y)


@jit
def max_turn_rate(v: float, lim: np.ndarray) -> float:
    w = lim[L_WMAX]
    if lim[L_TANBANK] > 0.0 and v > 1e-9:
        w = min(w, lim[L_G] * lim[L_TANBANK] / v)
    return w


@jit
def step_one(s: np.ndarray, psi_cmd: float, v_cmd: float, alt_cmd: float,
             lim: np.ndarray, dt: float) -> None:
    """Advance one vehicle's state row ``s`` in place by ``dt`` toward the setpoint."""
    v0 = s[S_V]
    vc = min(max(v_cmd, lim[L_VMIN]), lim[L_VMAX])
    dv = min(max(vc - v0, -lim[L_AMAX] * dt), lim[L_AMAX] * dt)
    v1 = min(max(v0 + dv, lim[L_VMIN]), lim[L_VMAX])
    wmax = max_turn_rate(v1, lim)
    w = min(max(wrap_angle(psi_cmd - s[S_PSI]) / dt, -wmax), wmax)
    # Midpoint rule: exact for a constant-rate arc up to O(dt³); the setpoint acts
    # within the step it is given (Eq. 5 would delay it by one step).
    psi_mid = s[S_PSI] + 0.5 * w * dt
    v_mid = 0.5 * (v0 + v1)
    s[S_X] += v_mid * math.cos(psi_mid) * dt
    s[S_Y] += v_mid * math.sin(psi_mid) * dt
    s[S_PSI] = wrap_angle(s[S_PSI] + w * dt)
    s[S_V] = v1
    s[S_W] = w
    climb = lim[L_CLIMB] * dt
    s[S_ALT] += min(max(alt_cmd - s[S_ALT], -climb), climb)


@jit
def step_point_mass(s: np.ndarray, psi_cmd: float, v_cmd: float, alt_cmd: float,
                    lim: np.ndarray, dt: float) -> None:
    """:func:`step_one` for a holonomic point mass: the setpoint is a commanded velocity."""
    vc = min(max(v_cmd, lim[L_VMIN]), lim[L_VMAX])
    vx0, vy0 = s[S_V] * math.cos(s[S_PSI]), s[S_V] * math.sin(s[S_PSI])
    dx, dy = vc * math.cos(psi_cmd) - vx0, vc * math.sin(psi_cmd) - vy0
    d = norm2(dx, dy)
    k = min(1.0, lim[L_AMAX] * dt / d) if d > 1e-12 else 0.0
    vx1, vy1 = vx0 + k * dx, vy0 + k * dy  # |v1| ≤ max(|v0|, vc): never above max_speed
    s[S_X] += 0.5 * (vx0 + vx1) * dt
    s[S_Y] += 0.5 * (vy0 + vy1) * dt
    v1 = norm2(vx1, vy1)
    if v1 > 1e-9:
        s[S_PSI] = math.atan2(vy1, vx1)
    s[S_V] = v1
    s[S_W] = 0.0  # no bank: telemetry shows it level
    climb = lim[L_CLIMB] * dt
    s[S_ALT] += min(max(alt_cmd - s[S_ALT], -climb), climb)


@jit(inline="always")
def step_vehicle(s: np.ndarray, psi_cmd: float, v_cmd: float, alt_cmd: float,
                 lim: np.ndarray, dt: float) -> None:
    """The step of the vehicle model in ``lim`` (:data:`L_MODEL`)."""
    if lim[L_MODEL] == MODEL_POINT_MASS:
        step_point_mass(s, psi_cmd, v_cmd, alt_cmd, lim, dt)
    else:
        step_one(s, psi_cmd, v_cmd, alt_cmd, lim, dt)


@jit
def step_batch(states: np.ndarray, setpoints: np.ndarray, lim: np.ndarray, dt: float) -> None:
    """Advance ``states[N, STATE_DIM]`` in place; ``setpoints[N, 3]`` = heading, speed, alt."""
    for i in range(states.shape[0]):
        step_vehicle(states[i], setpoints[i, 0], setpoints[i, 1], setpoints[i, 2], lim, dt)


@jit
def action_to_setpoint(ax: float, ay: float, psi_now: float, lim: np.ndarray) -> tuple:
    """Policy action (velocity vector in [-1, 1]²) → (heading rad, speed u/s)."""
    mag = math.sqrt(ax * ax + ay * ay)
    psi = psi_now if mag < _DEADZONE else math.atan2(ay, ax)
    v = lim[L_VMIN] + (lim[L_VMAX] - lim[L_VMIN]) * min(mag, 1.0)
    return psi, v


def bank_angle(v: float, w: float, metres_per_unit: float) -> float:
    """Roll of a coordinated turn at speed ``v`` (u/s) and yaw rate ``w`` (rad/s)."""
    return math.atan2(v * metres_per_unit * w, G)
