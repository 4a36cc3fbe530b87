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
from uavbridge.sim.jit import jit
from uavbridge.sim.obs_spec import (
    K_OBSTACLES,
    K_TARGETS,
    K_UAVS,
    OBS_OFF,
    OBS_W,
    OWN_OFF,
    TASK_OFF,
    TGT_OFF,
    TGT_W,
    UAV_OFF,
    UAV_W,
)
from uavbridge.sim.params import (
    KIND_ENCIRCLE,
    P_CX,
    P_CY,
    P_HOLD,
    P_K,
    P_KIND,
    P_L,
    P_RING_IN,
    P_RING_OUT,
    P_TOL,
    P_UAV_R,
    P_UAV_VMAX,
    P_XMAX,
    P_XMIN,
    P_YMAX,
    P_YMIN,
)
from uavbridge.sim.vehicle import S_PSI, S_V, S_X, S_Y, norm2


@jit
def geometry(uav, uav_ok, tgt, tgt_ok, obst, obst_ok, P, d_ut, d_uu, g_uo, near, fill, kin, tv):
    """Fill the tables every later stage reads: ``d_ut[N,T]`` centre distances
    UAV–target, ``d_uu[N,N]`` UAV–UAV, ``g_uo[N,M]`` UAV–obstacle surface gaps; ``near[N]``
    each UAV's nearest target (−1 if none); ``fill[T]`` UAVs in each target's ring that are
    nearest to it; ``kin[N,4]`` UAV cos ψ, sin ψ, vx, vy; ``tv[T,2]`` target velocity."""
    N, T, M = uav.shape[0], tgt.shape[0], obst.shape[0]
    rin, rout = P[P_RING_IN], P[P_RING_OUT]
    ru = P[P_UAV_R]
    for j in range(T):
        fill[j] = 0
        tv[j, 0] = tgt[j, S_V] * math.cos(tgt[j, S_PSI])
        tv[j, 1] = tgt[j, S_V] * math.sin(tgt[j, S_PSI])
    for i in range(N):
        c, s = math.cos(uav[i, S_PSI]), math.sin(uav[i, S_PSI])
        kin[i, 0], kin[i, 1] = c, s
        kin[i, 2], kin[i, 3] = uav[i, S_V] * c, uav[i, S_V] * s
        xi, yi = uav[i, S_X], uav[i, S_Y]
        for u in range(i + 1, N):
            d = norm2(uav[u, S_X] - xi, uav[u, S_Y] - yi)
            d_uu[i, u] = d
            d_uu[u, i] = d
        d_uu[i, i] = 0.0
        best, bj = np.inf, -1
        for j in range(T):
            d = norm2(tgt[j, S_X] - xi, tgt[j, S_Y] - yi)
            d_ut[i, j] = d
            if tgt_ok[j] and d < best:
                best, bj = d, j
        near[i] = bj
        if uav_ok[i] and bj >= 0 and rin <= best <= rout:
            fill[bj] += 1
        for m in range(M):
            g_uo[i, m] = norm2(obst[m, 0] - xi, obst[m, 1] - yi) - obst[m, 2] - ru


@jit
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


@jit(inline="always")
def _nearest(vals, i, ok, exclude, k, idx, dist) -> int:
    """The ``k`` smallest ``vals[i, j]`` (``ok[j]``, ``j != exclude``), nearest first, into
    ``idx``/``dist``; returns how many were found."""
    n = 0
    for j in range(vals.shape[1]):
        if j == exclude or not ok[j]:
            continue
        d = vals[i, j]
        if n == k and d >= dist[k - 1]:
            continue
        p = n if n < k else k - 1
        while p > 0 and dist[p - 1] > d:
            dist[p] = dist[p - 1]
            idx[p] = idx[p - 1]
            p -= 1
        dist[p] = d
        idx[p] = j
        if n < k:
            n += 1
    return n


@jit
def build_obs(uav, uav_ok, tgt, tgt_ok, obst, obst_ok, hold, P, d_ut, d_uu, g_uo, fill, kin, tv,
              idx, dist, out):
    """Write the observation of every UAV into ``out[N, OBS_DIM]`` (see ``obs_spec``).
    Call :func:`geometry` first for the tables; ``idx``, ``dist``: scratch of ≥ 4."""
    N = uav.shape[0]
    iL = 1.0 / P[P_L]  # reciprocals: a multiply is ~10× cheaper than a divide
    iv = 1.0 / P[P_UAV_VMAX]
    ik = 1.0 / P[P_K]
    iN = 1.0 / N
    for i in range(N):
        o = out[i]
        for q in range(o.shape[0]):
            o[q] = 0.0
        if not uav_ok[i]:
            continue
        x, y, v = uav[i, S_X], uav[i, S_Y], uav[i, S_V]
        vx, vy = kin[i, 2], kin[i, 3]
        o[OWN_OFF + 0] = (x - P[P_CX]) * iL
        o[OWN_OFF + 1] = (y - P[P_CY]) * iL
        o[OWN_OFF + 2] = kin[i, 0]
        o[OWN_OFF + 3] = kin[i, 1]
        o[OWN_OFF + 4] = v * iv
        o[OWN_OFF + 5] = (x - P[P_XMIN]) * iL
        o[OWN_OFF + 6] = (P[P_XMAX] - x) * iL
        o[OWN_OFF + 7] = (y - P[P_YMIN]) * iL
        o[OWN_OFF + 8] = (P[P_YMAX] - y) * iL
        o[TASK_OFF + 0] = P[P_RING_IN] * iL
        o[TASK_OFF + 1] = P[P_RING_OUT] * iL
        o[TASK_OFF + 2] = ik
        o[TASK_OFF + 3] = min(hold / P[P_HOLD], 1.0)
        for s in range(_nearest(d_ut, i, tgt_ok, -1, K_TARGETS, idx, dist)):
            j = idx[s]
            b = TGT_OFF + s * TGT_W
            rank, dij = 0, d_ut[i, j]
            for u in range(N):  # branch-free: the comparison is a coin flip
                rank += uav_ok[u] & (d_ut[u, j] < dij)
            o[b + 0] = 1.0
            o[b + 1] = (tgt[j, S_X] - x) * iL
            o[b + 2] = (tgt[j, S_Y] - y) * iL
            o[b + 3] = d_ut[i, j] * iL
            o[b + 4] = tv[j, 0] * iv
            o[b + 5] = tv[j, 1] * iv
            o[b + 6] = rank * iN
            o[b + 7] = fill[j] * ik
        for s in range(_nearest(d_uu, i, uav_ok, i, K_UAVS, idx, dist)):
            j = idx[s]
            b = UAV_OFF + s * UAV_W
            o[b + 0] = 1.0
            o[b + 1] = (uav[j, S_X] - x) * iL
            o[b + 2] = (uav[j, S_Y] - y) * iL
            o[b + 3] = d_uu[i, j] * iL
            o[b + 4] = (kin[j, 2] - vx) * iv
            o[b + 5] = (kin[j, 3] - vy) * iv
        for s in range(_nearest(g_uo, i, obst_ok, -1, K_OBSTACLES, idx, dist)):
            j = idx[s]
            b = OBS_OFF + s * OBS_W
            o[b + 0] = 1.0
            o[b + 1] = (obst[j, 0] - x) * iL
            o[b + 2] = (obst[j, 1] - y) * iL
            o[b + 3] = g_uo[i, j] * iL
            o[b + 4] = obst[j, 2] * iL


@jit
def hazards(uav, uav_ok, obst_ok, P, d_uu, g_uo, collided, outside) -> None:
    """Per UAV: ``collided[i]`` (touching another UAV or an obstacle), ``outside[i]``
    (centre beyond the world bounds)."""
    N, M = uav.shape[0], g_uo.shape[1]
    two_r = 2.0 * P[P_UAV_R]
    for i in range(N):
        c = False
        if uav_ok[i]:
            for u in range(N):
                if u != i and uav_ok[u] and d_uu[i, u] < two_r:
                    c = True
            for m in range(M):
                if obst_ok[m] and g_uo[i, m] < 0.0:
                    c = True
        collided[i] = c
        x, y = uav[i, S_X], uav[i, S_Y]
        outside[i] = uav_ok[i] and not (P[P_XMIN] <= x <= P[P_XMAX] and P[P_YMIN] <= y <= P[P_YMAX])
