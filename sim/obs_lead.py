"""The observation predicted over the delays it meets: one definition for env and bridge.

On the realistic vehicle a decision sees positions that are old (GPS latency plus the hold
between fixes), its setpoint reaches the vehicle later (link delay and decision jitter),
and the vehicle answers later still: the bank builds over the roll time constant before
the turn does, where the ideal step the policies learn on turns at once and flies the new
heading over the whole decision. A memoryless policy then steers for where it was. Led by
``τ``, the observation is predicted to the middle of the interval its setpoint acts over —
the ground-station side of what an EKF's delayed-fusion horizon does for GPS lag
(ArduPilot EKF3 ``EK3_GPS_DELAY``): own position and the walls move along the own ground
velocity (the GPS fix's, so the track in wind; heading × speed where there is none),
every neighbour along its own velocity, targets (telemetry sends them
as truth) by the setpoint's delay only, obstacles stay. Slots are not re-sorted.

The lead comes from the mission (``sim/env.py``'s ``world_lead``: the middle of its
``sensors:`` and ``uav.response.roll_tau`` ranges), the same for the env and the bridge, so
``eval`` and ``fly`` give the policy the same input for the same sensed world; the ideal
step has no lead.
"""

from __future__ import annotations

import numpy as np

from uavbridge.sim.jit import jit
from uavbridge.sim.obs_spec import (
    K_OBSTACLES, K_TARGETS, K_UAVS, OBS_DIM, OBS_OFF, OBS_W, OBSTACLE, OWN, OWN_OFF, TARGET,
    TGT_OFF, TGT_W, UAV, UAV_OFF, UAV_W,
)

LEADS = ("auto", "off")
"""``--lead`` values besides a number of seconds."""


def _at(fields, off: int = 0) -> dict[str, int]:
    return {f.name: off + i for i, f in enumerate(fields)}


_O, _T, _U, _B = _at(OWN, OWN_OFF), _at(TARGET), _at(UAV), _at(OBSTACLE)


def expected_lead(sensors) -> tuple[float, float]:
    """→ (own-state age at the instant a setpoint reaches the vehicle, the setpoint's own
    delay), seconds: the middle of each ``sensors:`` range (a ``mission_realism.Sensors``)."""
    def mid(r) -> float:
        return 0.5 * (r.min + r.max) * 1e-3
    sp = mid(sensors.setpoint_delay_ms) + 0.5 * sensors.decision_jitter_ms * 1e-3
    return mid(sensors.gps_lag_ms) + 0.5 / sensors.gps_rate_hz + sp, sp


def parse_lead(value: str | float | None) -> float | None:
    """A ``--lead`` value → seconds, or ``None`` for ``auto``; raises ``ValueError``."""
    if value is None or value == "auto":
        return None
    if value == "off":
        return 0.0
    try:
        s = float(value)
    except (TypeError, ValueError):
        s = float("nan")
    if not 0.0 <= s <= 2.0:
        raise ValueError(f"lead must be auto, off or 0–2 seconds, got {value!r}")
    return s


_X, _Y, _COS, _SIN, _SPEED = (_O[k] for k in ("x", "y", "cos_psi", "sin_psi", "speed"))
_WX0, _WX1, _WY0, _WY1 = (_O[k] for k in ("wall_xmin", "wall_xmax", "wall_ymin", "wall_ymax"))
_TP, _TDX, _TDY, _TD, _TVX, _TVY = (_T[k] for k in ("present", "dx", "dy", "dist", "vx", "vy"))
_UP, _UDX, _UDY, _UD, _UVX, _UVY = (_U[k] for k in ("present", "dx", "dy", "dist", "dvx", "dvy"))
_BP, _BDX, _BDY, _BG = (_B[k] for k in ("present", "dx", "dy", "gap"))


@jit
def _lead_rows(o, rows, k_own, k_tgt, vel, use_vel, t_ext):
    """``o`` [R, OBS_DIM] in place, the rows where ``rows`` [R] is true (all: ``rows``
    empty); ``k_*``: lead ×
    max speed / extent (a unit velocity field's displacement); with ``use_vel`` the own
    displacement is ``vel[r, 0:2]`` (u/s) × ``t_ext`` (lead / extent) instead."""
    every = rows.shape[0] == 0
    for r in range(o.shape[0]):
        if not every and not rows[r]:
            continue
        if use_vel:
            sx, sy = vel[r, 0] * t_ext, vel[r, 1] * t_ext
        else:
            sp = o[r, _SPEED] * k_own
            sx, sy = o[r, _COS] * sp, o[r, _SIN] * sp
        o[r, _X] += sx
        o[r, _Y] += sy
        o[r, _WX0] += sx
        o[r, _WX1] -= sx
        o[r, _WY0] += sy
        o[r, _WY1] -= sy
        for j in range(K_TARGETS):
            b = TGT_OFF + j * TGT_W
            if o[r, b + _TP] != 0.0:
                o[r, b + _TDX] += o[r, b + _TVX] * k_tgt - sx
                o[r, b + _TDY] += o[r, b + _TVY] * k_tgt - sy
                o[r, b + _TD] = np.hypot(o[r, b + _TDX], o[r, b + _TDY])
        for j in range(K_UAVS):  # both ends led: the offset moves by the relative velocity
            b = UAV_OFF + j * UAV_W
            if o[r, b + _UP] != 0.0:
                o[r, b + _UDX] += o[r, b + _UVX] * k_own
                o[r, b + _UDY] += o[r, b + _UVY] * k_own
                o[r, b + _UD] = np.hypot(o[r, b + _UDX], o[r, b + _UDY])
        for j in range(K_OBSTACLES):
            b = OBS_OFF + j * OBS_W
            if o[r, b + _BP] != 0.0:
                d0 = np.hypot(o[r, b + _BDX], o[r, b + _BDY])
                o[r, b + _BDX] -= sx
                o[r, b + _BDY] -= sy
                o[r, b + _BG] += np.hypot(o[r, b + _BDX], o[r, b + _BDY]) - d0


def lead_observation(obs: np.ndarray, extent: float, max_speed: float, tau: float,
                     tau_target: float, rows: np.ndarray | None = None,
                     vel: np.ndarray | None = None) -> None:
    """Lead ``obs`` [..., OBS_DIM] (C-contiguous float32; lengths / ``extent``, speeds /
    ``max_speed``) in place: own state and neighbours by ``tau`` s, targets by
    ``tau_target`` s; with ``rows`` (a bool mask of ``obs``'s leading axis) only those.
    ``vel`` [..., ≥ 2] (columns 0, 1: the own ground velocity, u/s, as the GPS reports it):
    the own state moves along it — in wind the track, not the nose — else along heading ×
    speed."""
    if tau == 0.0 and tau_target == 0.0:
        return  # bit for bit the observation itself
    if not obs.flags.c_contiguous:
        raise ValueError("lead_observation needs a C-contiguous observation array")
    o = obs.reshape(-1, OBS_DIM)  # a view: the kernel writes through it
    if rows is None:
        mask = _EVERY
    else:
        per = o.shape[0] // (obs.shape[0] if obs.ndim > 1 else 1)
        mask = np.repeat(np.asarray(rows, np.bool_), per)
    if vel is None:
        v = _NO_VEL
    else:
        v = vel.reshape(o.shape[0], -1)
        if v.dtype != np.float64 or not v.flags.c_contiguous:
            v = np.ascontiguousarray(v, np.float64)
    k = max_speed / extent
    _lead_rows(o, mask, k * tau, k * tau_target, v, vel is not None, tau / extent)


_EVERY = np.zeros(0, np.bool_)  # an empty row mask: every row
_NO_VEL = np.zeros((1, 2))
