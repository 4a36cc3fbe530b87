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

**The realistic vehicle** (``sk[SK_ON] = 1``, :func:`realistic_model`): step 1 predicts UAV
``i`` with the realistic vehicle's own guidance and airframe (``fleet.vehicle_fly_with``)
at ``SHIELD_STEP_S`` from what telemetry tells of it (``kin``: ground velocity, airspeed,
bank, the setpoint it flies now): its position carried ``SK_LAG`` s forward along its
ground velocity (the position's latency), the setpoint now flown held for ``SK_DELAY`` s
(the link's delay), then the candidate; the wind is its own estimate, ground velocity −
airspeed along the nose. The vehicle row is the mission's nominal one (the middle of each
range: the filter knows the autopilot's tuning, not the episode's draw). Every other UAV
flies its own new setpoint on the same model (the plan of each is made once per decision
and remade when the filter changes its setpoint, so a later UAV avoids an earlier one's
final plan). The separation required grows by ``GROW_SIGMAS`` gust σ per second ahead, for
what the model cannot know (σ at least ``GROW_FLOOR_MPS`` off nominal).

The env calls :func:`shield_world` for every env inside its step kernel; the bridge calls
:func:`shield_batch` on the world it rebuilds from telemetry, with the fleet's ages.
"""

from __future__ import annotations

import math

import numpy as np

from uavbridge.mission import Mission
from uavbridge.sim.airframe import A_PHI, A_VGX, A_VGY, AF_DIM
from uavbridge.sim.fleet import vehicle_constants, vehicle_fly_with
from uavbridge.sim.guidance import guided_law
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
from uavbridge.sim.realism_params import (
    Q_DIM, Q_GPS_LAG, Q_GUST_SIG, Q_H, Q_JITTER, Q_SP_DELAY, Q_VMAX, Q_WIND_SPD, derive_row, pack_ranges,
)
from uavbridge.sim.vehicle import (
    L_AMAX, L_VMAX, L_VMIN, S_ALT, S_PSI, S_V, S_X, S_Y, max_turn_rate, wrap_angle,
)
from uavbridge.sim.wind_triangle import wind_estimate

HEADING_STEP = math.radians(15.0)
HEADING_STEPS = 12     # each side: 12 × 15° = 180°
W_V = 0.5              # rad: a change over the full speed range weighs like ~29° of heading

# ``kin[N, KN_DIM]``: what the realistic shield reads of each UAV besides its state row
KN_VX, KN_VY, KN_VAIR, KN_PHI, KN_PSI_SP, KN_V_SP, KN_WE, KN_WN = range(8)
KN_DIM = 8  # ground velocity (u/s), airspeed (u/s), bank (rad), the setpoint flown now, and
            # the autopilot's wind estimate (u/s; sim/wind_triangle.py)
# ``sk[SK_DIM]``: the shield's vehicle model (zeros: the ideal step)
SK_ON, SK_LAW, SK_ACCEL, SK_DELAY, SK_LAG, SK_GROW = range(6)
SK_DIM = 6
SHIELD_STEP_S = 0.1  # the realistic prediction's physics step (roll lag τ ≥ 0.3 s)
GROW_SIGMAS = 2.0
"""The realistic prediction's separation grows by this many gust σ (u/s) × the time ahead:
what gusts, the position's latency and the link's delay make uncertain (docs/design.md)."""
GROW_FLOOR_MPS = 1.5
"""m/s: the σ that growth assumes at least, off ``nominal``: in calm air the latency's and
delay's spread, the noise and the episode's airframe draw still make the prediction
uncertain (without it s5 in calm air with the sensors had 10 % collisions; docs/design.md)."""


def realistic_model(m: Mission, profile: str = "ardupilot", nominal: bool = False,
                    gps_period_s: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``(sq, sk)``: the nominal vehicle row (``realism_params`` layout, the middle of each
    range, calm: the wind is estimated per UAV) at ``SHIELD_STEP_S``, and the model's
    configuration — the guided law, the expected setpoint delay (middle of its range + half
    the jitter), position latency (middle of the GPS lag + half a fix period; 0 when
    ``nominal``) and the growth of its separation (``GROW_SIGMAS`` × the middle gust σ, at
    least ``GROW_FLOOR_MPS`` off ``nominal``)."""
    lo, hi = pack_ranges(m, profile, 1.0 / SHIELD_STEP_S, nominal)
    sq = 0.5 * (lo + hi)
    sq[Q_WIND_SPD] = 0.0
    derive_row(sq)
    sk = np.zeros(SK_DIM)
    sk[SK_ON] = 1.0
    sk[SK_LAW], sk[SK_ACCEL] = guided_law(m, profile)
    sk[SK_DELAY] = sq[Q_SP_DELAY] + 0.5 * sq[Q_JITTER]
    if gps_period_s is None:
        gps_period_s = 1.0 / (m.sensors.gps_rate_hz if m.sensors else 5.0)
    sk[SK_LAG] = 0.0 if nominal else sq[Q_GPS_LAG] + 0.5 * gps_period_s
    floor = 0.0 if nominal else GROW_FLOOR_MPS / m.world.metres_per_unit
    sk[SK_GROW] = GROW_SIGMAS * max(sq[Q_GUST_SIG], floor)
    return sq, sk


def ideal_model() -> tuple[np.ndarray, np.ndarray]:
    """``(sq, sk)`` of the ideal step (the env twin): the shield's own turn law."""
    return np.zeros(Q_DIM), np.zeros(SK_DIM)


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
def _plan_start(i, uav, kin, sk, s, out) -> tuple:
    """Start UAV ``i``'s plan: ``s`` (an ``AF_DIM`` row) its state from telemetry, its
    position carried over the position's latency, ``out[0]`` that position; → the wind
    estimate (u/s) it flies in."""
    k = kin[i]
    vx, vy, va, psi = k[KN_VX], k[KN_VY], max(k[KN_VAIR], 1e-9), uav[i, S_PSI]
    for d in range(AF_DIM):
        s[d] = 0.0
    s[S_X], s[S_Y] = uav[i, S_X] + vx * sk[SK_LAG], uav[i, S_Y] + vy * sk[SK_LAG]
    s[S_ALT], s[S_PSI], s[S_V] = uav[i, S_ALT], psi, va
    s[A_PHI], s[A_VGX], s[A_VGY] = k[KN_PHI], vx, vy
    out[0, 0], out[0, 1] = s[S_X], s[S_Y]
    return wind_estimate(vx, vy, va, psi)


@jit(inline="always")
def _plan_step(n, i, psi_t, v_t, uav, kin, sq, sk, s, out, we, wn, consts) -> None:
    """Step ``n`` of the plan: ``out[n + 1]`` after one ``SHIELD_STEP_S`` — the setpoint
    flown now while the link's delay lasts, then (ψ_t, v_t)."""
    if n * sq[Q_H] + 1e-9 < sk[SK_DELAY]:
        cc, cv = kin[i, KN_PSI_SP], kin[i, KN_V_SP]
    else:
        cc, cv = psi_t, v_t
    vehicle_fly_with(s, cc, cv, uav[i, S_ALT], int(sk[SK_LAW]), sq, we, wn, consts)
    out[n + 1, 0], out[n + 1, 1] = s[S_X], s[S_Y]


@jit(inline="always")
def _plan(i, psi_t, v_t, uav, kin, sq, sk, s, out) -> None:
    """UAV ``i``'s predicted positions ``out[k] = (x, y)`` at ``k·SHIELD_STEP_S`` flying
    (ψ_t, v_t) after the link's delay, on the realistic vehicle (module docstring); ``s``
    (an ``AF_DIM`` row) ends as its state at the horizon."""
    we, wn = _plan_start(i, uav, kin, sk, s, out)
    consts = vehicle_constants(sq, int(sk[SK_LAW]), sk[SK_ACCEL])
    for n in range(out.shape[0] - 1):
        _plan_step(n, i, psi_t, v_t, uav, kin, sq, sk, s, out, we, wn, consts)


@jit(inline="always")
def _clearance_real(i, psi_t, v_t, uav, kin, uav_ok, age, obst, obst_ok, P, lim, sq, sk, buf,
                    floor) -> float:
    """:func:`_clearance` of the realistic vehicle against the other UAVs' plans
    ``buf[2]`` (:func:`_plan` of each one's setpoint); ``buf``: (state row, own plan,
    plans)."""
    s, mine, plans = buf
    # the own plan is flown step by step beside the checks, so a candidate that fails
    # early (most of a search's) costs only the steps up to its violation
    we, wn = _plan_start(i, uav, kin, sk, s, mine)
    consts = vehicle_constants(sq, int(sk[SK_LAW]), sk[SK_ACCEL])
    margin, wfrac = P[P_SH_MARGIN], P[P_SH_TURN]
    ru, N, M = P[P_UAV_R], uav.shape[0], obst.shape[0]
    own_pad = age[i] * math.sqrt(kin[i, KN_VX] ** 2 + kin[i, KN_VY] ** 2)
    c = _bound_slack(mine[0, 0], mine[0, 1], P, margin)
    grow = sk[SK_GROW] * sq[Q_H]  # the prediction's uncertainty, per step (gusts, lag, delay)
    for n in range(mine.shape[0] - 1):
        _plan_step(n, i, psi_t, v_t, uav, kin, sq, sk, s, mine, we, wn, consts)
        x0, y0 = mine[n, 0], mine[n, 1]
        pad = grow * (n + 1)
        dx, dy = mine[n + 1, 0] - x0, mine[n + 1, 1] - y0
        for j in range(N):
            if j == i or not uav_ok[j]:
                continue
            need = 2.0 * ru + margin + pad + own_pad + age[j] * math.sqrt(
                kin[j, KN_VX] ** 2 + kin[j, KN_VY] ** 2)
            rx, ry = x0 - plans[j, n, 0], y0 - plans[j, n, 1]
            ex = dx - (plans[j, n + 1, 0] - plans[j, n, 0])
            ey = dy - (plans[j, n + 1, 1] - plans[j, n, 1])
            if math.sqrt(rx * rx + ry * ry) - need - math.sqrt(ex * ex + ey * ey) > c:
                continue  # cannot come nearer than c within this step
            c = min(c, _seg_dist(rx, ry, ex, ey) - need)
        for m in range(M):
            if obst_ok[m]:
                d = _seg_dist(x0 - obst[m, 0], y0 - obst[m, 1], dx, dy)
                c = min(c, d - obst[m, 2] - ru - margin - pad)
        c = min(c, _bound_slack(mine[n + 1, 0], mine[n + 1, 1], P, margin + pad))
        if c < floor:
            return c
    return min(c, _circle_slack(s[S_X], s[S_Y], s[S_PSI], s[S_V], obst, obst_ok, P, lim, wfrac,
                                margin))


@jit(inline="always")
def _clear(i, psi_t, v_t, uav, kin, uav_ok, age, obst, obst_ok, P, lim, sq, sk, buf,
           floor) -> float:
    if sk[SK_ON] != 0.0:
        return _clearance_real(i, psi_t, v_t, uav, kin, uav_ok, age, obst, obst_ok, P, lim, sq,
                               sk, buf, floor)
    return _clearance(i, psi_t, v_t, uav, uav_ok, age, obst, obst_ok, P, lim, floor)


@jit(inline="always")
def shield_one(i, psi_c, v_c, uav, kin, uav_ok, age, obst, obst_ok, P, lim, sq, sk,
               buf) -> tuple:
    """UAV ``i``'s filtered setpoint → (ψ, v, intervened)."""
    vmin, vmax = lim[L_VMIN], lim[L_VMAX]
    v_c = min(max(v_c, vmin), vmax)
    if _clear(i, psi_c, v_c, uav, kin, uav_ok, age, obst, obst_ok, P, lim, sq, sk, buf, 0.0) >= 0.0:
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
            c = _clear(i, psi, v, uav, kin, uav_ok, age, obst, obst_ok, P, lim, sq, sk, buf,
                       floor)
            if c >= 0.0:
                best_cost, best_psi, best_v = cost, psi, v
            elif c > fb_c:
                fb_c, fb_psi, fb_v = c, psi, v
    if best_cost < math.inf:
        return best_psi, best_v, True
    return fb_psi, fb_v, True


@jit(inline="always")
def shield_world(uav, kin, uav_ok, age, obst, obst_ok, P, lim, sq, sk, cmd, active, dpsi,
                 dv) -> None:
    """Filter ``cmd[N, 2]`` (ψ, v per UAV) of one world in place; per UAV ``active`` (it
    changed the setpoint), ``dpsi`` |Δψ| rad, ``dv`` |Δv|. All read the state before any
    UAV moves. Off (``P[P_SHIELD] == 0``): ``cmd`` passes and the records are zero.
    ``kin``, ``sq``, ``sk``: the realistic model's inputs (:func:`realistic_model`;
    :func:`ideal_model` for the ideal step, whose ``kin`` is not read)."""
    for i in range(uav.shape[0]):
        active[i], dpsi[i], dv[i] = False, 0.0, 0.0
    if P[P_SHIELD] == 0.0:
        return
    N = uav.shape[0]
    steps = max(int(math.ceil(P[P_SH_HORIZON] / sq[Q_H] - 1e-9)), 1) if sk[SK_ON] != 0.0 else 0
    buf = (np.empty(AF_DIM), np.empty((steps + 1, 2)), np.empty((N, steps + 1, 2)))
    if sk[SK_ON] != 0.0:  # every UAV's plan for its new setpoint; updated as the filter changes one
        for j in range(N):
            if uav_ok[j]:
                _plan(j, cmd[j, 0], cmd[j, 1], uav, kin, sq, sk, buf[0], buf[2][j])
    for i in range(N):
        if not uav_ok[i]:
            continue
        psi, v, act = shield_one(i, cmd[i, 0], cmd[i, 1], uav, kin, uav_ok, age, obst, obst_ok, P,
                                 lim, sq, sk, buf)
        if act and sk[SK_ON] != 0.0:
            _plan(i, psi, v, uav, kin, sq, sk, buf[0], buf[2][i])
        if act:
            active[i] = True
            dpsi[i] = abs(wrap_angle(psi - cmd[i, 0]))
            dv[i] = abs(v - cmd[i, 1])
            cmd[i, 0], cmd[i, 1] = psi, v


@jit
def shield_batch(uav, kin, uav_ok, age, obst, obst_ok, P, lim, sq, sk, cmd, active, dpsi,
                 dv) -> None:
    """:func:`shield_world` as a callable kernel (the bridge, tests)."""
    shield_world(uav, kin, uav_ok, age, obst, obst_ok, P, lim, sq, sk, cmd, active, dpsi, dv)
