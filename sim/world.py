"""Per-world geometry, the success test and the observation builder (compiled).

Each function takes one world — UAV states ``uav[N, STATE_DIM]``, targets ``tgt[T, STATE_DIM]``,
obstacles ``obst[M, 3]`` (x, y, radius) with presence masks — so the env kernel (one world
per env) and the bridge (one world rebuilt from telemetry) call the very same code.

Success test (task.kind = encircle), the paper leaves it open; ours: every UAV belongs to
its nearest target; each target must have exactly ``k`` UAVs inside its ring
``inner ≤ d ≤ outer``, and when ``k ≥ 2`` the smallest angular gap between them (seen from
the target) must be at least ``360°/k − tolerance``. The env requires this to hold for
``hold_steps`` consecutive steps with no collision. (kind = reach: at least ``k`` UAVs inside
each target's ring, no angular condition.)
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from uavbridge.sim.obs_spec import (
    K_OBSTACLES, K_TARGETS, K_UAVS, OBS_OFF, OBS_W, OWN_OFF, TASK_OFF, TGT_OFF, TGT_W, UAV_OFF,
    UAV_W,
)
from uavbridge.sim.params import (
    KIND_ENCIRCLE, P_CX, P_CY, P_HOLD, P_K, P_KIND, P_L, P_RING_IN, P_RING_OUT, P_TOL,
    P_UAV_R, P_UAV_VMAX, P_XMAX, P_XMIN, P_YMAX, P_YMIN,
)
from uavbridge.sim.vehicle import S_PSI, S_V, S_X, S_Y


@njit(cache=True)
def geometry(uav, uav_ok, tgt, tgt_ok, obst, obst_ok, P, d_ut, d_uu, g_uo, near, fill):
    """Fill distance tables: ``d_ut[N,T]`` centre distances UAV–target, ``d_uu[N,N]``
    UAV–UAV, ``g_uo[N,M]`` UAV–obstacle surface gaps; ``near[N]`` each UAV's nearest
    target (−1 if none); ``fill[T]`` UAVs in each target's ring that are nearest to it."""
    N, T, M = uav.shape[0], tgt.shape[0], obst.shape[0]
    rin, rout = P[P_RING_IN], P[P_RING_OUT]
    ru = P[P_UAV_R]
    for j in range(T):
        fill[j] = 0
    for i in range(N):
        xi, yi = uav[i, S_X], uav[i, S_Y]
        for l in range(i + 1, N):
            d = math.hypot(uav[l, S_X] - xi, uav[l, S_Y] - yi)
            d_uu[i, l] = d
            d_uu[l, i] = d
        d_uu[i, i] = 0.0
        best, bj = np.inf, -1
        for j in range(T):
            d = math.hypot(tgt[j, S_X] - xi, tgt[j, S_Y] - yi)
            d_ut[i, j] = d
            if tgt_ok[j] and d < best:
                best, bj = d, j
        near[i] = bj
        if uav_ok[i] and bj >= 0 and rin <= best <= rout:
            fill[bj] += 1
        for m in range(M):
            g_uo[i, m] = math.hypot(obst[m, 0] - xi, obst[m, 1] - yi) - obst[m, 2] - ru


@njit(cache=True)
def formation_holds(uav, uav_ok, tgt, tgt_ok, P, d_ut, near, fill, bear) -> bool:
    """The success geometry of this instant (see module doc). ``bear`` is scratch ≥ N."""
    N, T = uav.shape[0], tgt.shape[0]
    k = int(P[P_K])
    for j in range(T):
        if not tgt_ok[j]:
            continue
        if P[P_KIND] == KIND_ENCIRCLE:
            if fill[j] != k:
                return False
        elif fill[j] < k:
            return False
        if P[P_KIND] != KIND_ENCIRCLE or k < 2:
            continue
        n = 0
        for i in range(N):
            if uav_ok[i] and near[i] == j and P[P_RING_IN] <= d_ut[i, j] <= P[P_RING_OUT]:
                b = math.atan2(uav[i, S_Y] - tgt[j, S_Y], uav[i, S_X] - tgt[j, S_X])
                p = n  # insertion sort: k is small
                while p > 0 and bear[p - 1] > b:
                    bear[p] = bear[p - 1]
                    p -= 1
                bear[p] = b
                n += 1
        gap = bear[0] + 2.0 * math.pi - bear[n - 1]
        for p in range(1, n):
            gap = min(gap, bear[p] - bear[p - 1])
        if gap < 2.0 * math.pi / k - P[P_TOL]:
            return False
    return True


@njit(cache=True, inline="always")
def _take_nearest(vals, i, ok, exclude, taken, n_taken) -> int:
    """Index of the smallest ``vals[i, j]`` with ``ok[j]``, ``j != exclude``, not yet in
    ``taken[:n_taken]``; −1 if none."""
    best, bj = np.inf, -1
    for j in range(vals.shape[1]):
        if j == exclude or not ok[j] or vals[i, j] >= best:
            continue
        dup = False
        for q in range(n_taken):
            if taken[q] == j:
                dup = True
                break
        if not dup:
            best, bj = vals[i, j], j
    return bj


@njit(cache=True)
def build_obs(uav, uav_ok, tgt, tgt_ok, obst, obst_ok, hold, P, d_ut, d_uu, g_uo, fill, out):
    """Write the observation of every UAV into ``out[N, OBS_DIM]`` (see ``obs_spec``).
    Call :func:`geometry` first for the distance tables."""
    N = uav.shape[0]
    L = P[P_L]
    vmax = P[P_UAV_VMAX]
    k = P[P_K]
    taken = np.empty(max(K_UAVS, K_TARGETS, K_OBSTACLES), np.int64)
    for i in range(N):
        o = out[i]
        o[:] = 0.0
        if not uav_ok[i]:
            continue
        x, y, psi, v = uav[i, S_X], uav[i, S_Y], uav[i, S_PSI], uav[i, S_V]
        vx, vy = v * math.cos(psi), v * math.sin(psi)
        o[OWN_OFF + 0] = (x - P[P_CX]) / L
        o[OWN_OFF + 1] = (y - P[P_CY]) / L
        o[OWN_OFF + 2] = math.cos(psi)
        o[OWN_OFF + 3] = math.sin(psi)
        o[OWN_OFF + 4] = v / vmax
        o[OWN_OFF + 5] = (x - P[P_XMIN]) / L
        o[OWN_OFF + 6] = (P[P_XMAX] - x) / L
        o[OWN_OFF + 7] = (y - P[P_YMIN]) / L
        o[OWN_OFF + 8] = (P[P_YMAX] - y) / L
        o[TASK_OFF + 0] = P[P_RING_IN] / L
        o[TASK_OFF + 1] = P[P_RING_OUT] / L
        o[TASK_OFF + 2] = 1.0 / k
        o[TASK_OFF + 3] = min(hold / P[P_HOLD], 1.0)
        for s in range(K_TARGETS):
            j = _take_nearest(d_ut, i, tgt_ok, -1, taken, s)
            if j < 0:
                break
            taken[s] = j
            b = TGT_OFF + s * TGT_W
            tv, tp = tgt[j, S_V], tgt[j, S_PSI]
            rank = 0
            for l in range(N):
                if l != i and uav_ok[l] and d_ut[l, j] < d_ut[i, j]:
                    rank += 1
            o[b + 0] = 1.0
            o[b + 1] = (tgt[j, S_X] - x) / L
            o[b + 2] = (tgt[j, S_Y] - y) / L
            o[b + 3] = d_ut[i, j] / L
            o[b + 4] = tv * math.cos(tp) / vmax
            o[b + 5] = tv * math.sin(tp) / vmax
            o[b + 6] = rank / N
            o[b + 7] = fill[j] / k
        for s in range(K_UAVS):
            j = _take_nearest(d_uu, i, uav_ok, i, taken, s)
            if j < 0:
                break
            taken[s] = j
            b = UAV_OFF + s * UAV_W
            vj, pj = uav[j, S_V], uav[j, S_PSI]
            o[b + 0] = 1.0
            o[b + 1] = (uav[j, S_X] - x) / L
            o[b + 2] = (uav[j, S_Y] - y) / L
            o[b + 3] = d_uu[i, j] / L
            o[b + 4] = (vj * math.cos(pj) - vx) / vmax
            o[b + 5] = (vj * math.sin(pj) - vy) / vmax
        for s in range(K_OBSTACLES):
            j = _take_nearest(g_uo, i, obst_ok, -1, taken, s)
            if j < 0:
                break
            taken[s] = j
            b = OBS_OFF + s * OBS_W
            o[b + 0] = 1.0
            o[b + 1] = (obst[j, 0] - x) / L
            o[b + 2] = (obst[j, 1] - y) / L
            o[b + 3] = g_uo[i, j] / L
            o[b + 4] = obst[j, 2] / L


@njit(cache=True)
def hazards(uav, uav_ok, obst_ok, P, d_uu, g_uo, collided, outside) -> None:
    """Per UAV: ``collided[i]`` (touching another UAV or an obstacle), ``outside[i]``
    (centre beyond the world bounds)."""
    N, M = uav.shape[0], g_uo.shape[1]
    two_r = 2.0 * P[P_UAV_R]
    for i in range(N):
        c = False
        if uav_ok[i]:
            for l in range(N):
                if l != i and uav_ok[l] and d_uu[i, l] < two_r:
                    c = True
            for m in range(M):
                if obst_ok[m] and g_uo[i, m] < 0.0:
                    c = True
        collided[i] = c
        x, y = uav[i, S_X], uav[i, S_Y]
        outside[i] = uav_ok[i] and not (P[P_XMIN] <= x <= P[P_XMAX] and P[P_YMIN] <= y <= P[P_YMAX])
