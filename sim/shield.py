"""The safety shield: a filter between the policy's setpoint and the vehicle (compiled).

Method: a sampling-based predictive safety filter (K. P. Wabersich, M. N. Zeilinger, "A
predictive safety filter for learning-based control of constrained nonlinear dynamical
systems", Automatica 129, 2021) over velocity-obstacle-like candidates adapted to a fixed
wing (P. Fiorini, Z. Shiller, "Motion planning in dynamic environments using velocity
obstacles", IJRR 17(7), 1998). For each UAV:

1. The policy's setpoint (heading ψ_c, speed v_c) is *predicted*: the vehicle turns toward
   ψ_c at a fraction ``P[P_SH_TURN]`` of its turn-rate limit (bank and rate limits, the
   realistic vehicle's roll lag is the margin) and ramps its speed at ``max_accel``, for
   ``P[P_SH_HORIZON]`` seconds in steps of ``dt``. The other UAVs fly on at constant
   velocity; the required separation ``2·radius`` (the env's collision test,
   ``world.hazards``) grows by ``P[P_SH_MARGIN]`` and by ``age·speed`` of each UAV (the
   bridge's data age; 0 in the env). Each step is a straight chord; the closest approach on
   it is exact for the relative motion. Obstacles (circles) need ``radius + r_uav + margin``;
   the centre must stay ``margin`` inside the bounds.
2. A fixed wing cannot stop: at the horizon's end a full turn circle at the predicted rate
   (left or right) must fit inside the bounds and clear every obstacle.
3. The setpoint passes unchanged when nothing is predicted to be violated. Otherwise
   candidates ψ_c ± k·15° (k ≤ 12) × speeds {v_c, min, max} are tried, ordered by the
   deviation ``|Δψ| + W_V·|Δv|/(v_max − v_min)``; the least deviating safe one wins. If none is
   safe, the one with the largest predicted clearance.

The env calls :func:`shield_world` for every env inside its step kernel; the bridge calls
:func:`shield_batch` on the world it rebuilds from telemetry, with the fleet's ages.
"""

from __future__ import annotations

import math

from uavbridge.sim.jit import jit
from uavbridge.sim.params import (
    P_DT,
    P_SH_HORIZON,
    P_SH_MARGIN,
    P_SH_TURN,
    P_SHIELD,
    P_UAV_R,
    P_XMAX,
    P_XMIN,
    P_YMAX,
    P_YMIN,
)
from uavbridge.sim.vehicle import (
    L_AMAX, L_VMAX, L_VMIN, S_PSI, S_V, S_X, S_Y, max_turn_rate, wrap_angle,
)

HEADING_STEP = math.radians(15.0)
HEADING_STEPS = 12     # each side: 12 × 15° = 180°
W_V = 0.5              # rad: a change over the full speed range weighs like ~29° of heading


@jit(inline="always")
def _seg_dist(rx, ry, dx, dy) -> float:
    """Smallest |r + s·d| over s ∈ [0, 1]."""
    dd = dx * dx + dy * dy
    s = 0.0
    if dd > 1e-18:
        s = min(max(-(rx * dx + ry * dy) / dd, 0.0), 1.0)
    ex, ey = rx + s * dx, ry + s * dy
    return math.sqrt(ex * ex + ey * ey)


@jit(inline="always")
def _bound_slack(x, y, P, pad) -> float:
    return min(x - P[P_XMIN], P[P_XMAX] - x, y - P[P_YMIN], P[P_YMAX] - y) - pad


@jit(inline="always")
def _circle_slack(x, y, psi, v, obst, obst_ok, P, lim, wfrac, margin) -> float:
    """Best of the left / right turn circles at (x, y, ψ, v): its clearance of bounds and
    obstacles (≥ 0: the vehicle can circle there)."""
    R = v / max(max_turn_rate(v, lim) * wfrac, 1e-9)
    ru = P[P_UAV_R]
    best = -math.inf
    for side in (1.0, -1.0):
        cx, cy = x - side * R * math.sin(psi), y + side * R * math.cos(psi)
        c = _bound_slack(cx, cy, P, R + margin)
        for m in range(obst.shape[0]):
            if obst_ok[m]:
                d = math.sqrt((cx - obst[m, 0]) ** 2 + (cy - obst[m, 1]) ** 2)
                c = min(c, d - R - obst[m, 2] - ru - margin)
        best = max(best, c)
    return best


@jit(inline="always")
def _clearance(i, psi_t, v_t, uav, uav_ok, age, obst, obst_ok, P, lim, floor) -> float:
    """Smallest predicted slack of UAV ``i`` flying (ψ_t, v_t) over the horizon (< 0: a
    violation). Stops early once below ``floor`` (the caller cannot use it then)."""
    h = P[P_DT]
    steps = max(int(math.ceil(P[P_SH_HORIZON] / h - 1e-9)), 1)
    margin, wfrac = P[P_SH_MARGIN], P[P_SH_TURN]
    ru, N, M = P[P_UAV_R], uav.shape[0], obst.shape[0]
    x, y, psi, v = uav[i, S_X], uav[i, S_Y], uav[i, S_PSI], uav[i, S_V]
    own_pad = age[i] * v
    a = lim[L_AMAX] * h
    c = _bound_slack(x, y, P, margin)
    t = 0.0
    for _ in range(steps):
        # the law of vehicle.step_one, at the shield's reduced turn rate
        v1 = min(max(v + min(max(v_t - v, -a), a), lim[L_VMIN]), lim[L_VMAX])
        wmax = max_turn_rate(v1, lim) * wfrac
        w = min(max(wrap_angle(psi_t - psi) / h, -wmax), wmax)
        pm, vm = psi + 0.5 * w * h, 0.5 * (v + v1)
        dx, dy = vm * math.cos(pm) * h, vm * math.sin(pm) * h
        for j in range(N):
            if j == i or not uav_ok[j]:
                continue
            vj = uav[j, S_V]
            ox, oy = vj * math.cos(uav[j, S_PSI]), vj * math.sin(uav[j, S_PSI])
            need = 2.0 * ru + margin + own_pad + age[j] * vj
            rx, ry = x - uav[j, S_X] - ox * t, y - uav[j, S_Y] - oy * t
            if math.sqrt(rx * rx + ry * ry) - need - h * (lim[L_VMAX] + vj) > c:
                continue  # cannot come nearer than c within this step
            c = min(c, _seg_dist(rx, ry, dx - ox * h, dy - oy * h) - need)
        for m in range(M):
            if obst_ok[m]:
                d = _seg_dist(x - obst[m, 0], y - obst[m, 1], dx, dy)
                c = min(c, d - obst[m, 2] - ru - margin)
        x, y, psi, v, t = x + dx, y + dy, psi + w * h, v1, t + h
        c = min(c, _bound_slack(x, y, P, margin))
        if c < floor:
            return c
    return min(c, _circle_slack(x, y, psi, v, obst, obst_ok, P, lim, wfrac, margin))


@jit(inline="always")
def shield_one(i, psi_c, v_c, uav, uav_ok, age, obst, obst_ok, P, lim) -> tuple:
    """UAV ``i``'s filtered setpoint → (ψ, v, intervened)."""
    vmin, vmax = lim[L_VMIN], lim[L_VMAX]
    v_c = min(max(v_c, vmin), vmax)
    if _clearance(i, psi_c, v_c, uav, uav_ok, age, obst, obst_ok, P, lim, 0.0) >= 0.0:
        return psi_c, v_c, False
    span = max(vmax - vmin, 1e-9)
    best_cost, best_psi, best_v = math.inf, psi_c, v_c
    fb_c, fb_psi, fb_v = -math.inf, psi_c, v_c  # fallback: the largest clearance
    for k in range(2 * HEADING_STEPS + 1):
        off = HEADING_STEP * ((k + 1) // 2) * (1.0 if k % 2 == 1 else -1.0)
        if abs(off) >= best_cost:
            break  # ordered by |Δψ|: no later candidate can deviate less
        if k == 2 * HEADING_STEPS:
            continue  # −180° is +180°
        psi = wrap_angle(psi_c + off)
        for q in range(3):
            v = v_c if q == 0 else (vmin if q == 1 else vmax)
            if q > 0 and v == v_c:
                continue
            cost = abs(off) + W_V * abs(v - v_c) / span
            if cost >= best_cost:
                continue
            floor = 0.0 if best_cost < math.inf else fb_c
            c = _clearance(i, psi, v, uav, uav_ok, age, obst, obst_ok, P, lim, floor)
            if c >= 0.0:
                best_cost, best_psi, best_v = cost, psi, v
            elif c > fb_c:
                fb_c, fb_psi, fb_v = c, psi, v
    if best_cost < math.inf:
        return best_psi, best_v, True
    return fb_psi, fb_v, True


@jit(inline="always")
def shield_world(uav, uav_ok, age, obst, obst_ok, P, lim, cmd, active, dpsi, dv) -> None:
    """Filter ``cmd[N, 2]`` (ψ, v per UAV) of one world in place; per UAV ``active`` (it
    changed the setpoint), ``dpsi`` |Δψ| rad, ``dv`` |Δv|. All read the state before any
    UAV moves. Off (``P[P_SHIELD] == 0``): ``cmd`` passes and the records are zero."""
    for i in range(uav.shape[0]):
        active[i], dpsi[i], dv[i] = False, 0.0, 0.0
    if P[P_SHIELD] == 0.0:
        return
    for i in range(uav.shape[0]):
        if not uav_ok[i]:
            continue
        psi, v, act = shield_one(i, cmd[i, 0], cmd[i, 1], uav, uav_ok, age, obst, obst_ok, P, lim)
        if act:
            active[i] = True
            dpsi[i] = abs(wrap_angle(psi - cmd[i, 0]))
            dv[i] = abs(v - cmd[i, 1])
            cmd[i, 0], cmd[i, 1] = psi, v


@jit
def shield_batch(uav, uav_ok, age, obst, obst_ok, P, lim, cmd, active, dpsi, dv) -> None:
    """:func:`shield_world` as a callable kernel (the bridge, tests)."""
    shield_world(uav, uav_ok, age, obst, obst_ok, P, lim, cmd, active, dpsi, dv)
