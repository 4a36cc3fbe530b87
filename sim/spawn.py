"""A fresh episode of one world: targets, obstacles and the UAVs' launch line."""

from __future__ import annotations

import math

import numpy as np
from uavbridge.sim.jit import jit
from uavbridge.sim.params import (
    MODEL_STATIC,
    P_ORND_CLEAR,
    P_ORND_N,
    P_ORND_RMAX,
    P_ORND_RMIN,
    P_ORND_X0,
    P_ORND_X1,
    P_ORND_Y0,
    P_ORND_Y1,
    P_RING_OUT,
    P_SPAWN_HEADING,
    P_SPAWN_SEP,
    P_TGT_MODEL,
    P_TGT_SEP,
    P_TGT_SX0,
    P_TGT_SX1,
    P_TGT_SY0,
    P_TGT_SY1,
    P_UAV_ALT,
    P_UAV_R,
    P_UAV_SX0,
    P_UAV_SX1,
    P_UAV_SY0,
    P_UAV_SY1,
)
from uavbridge.sim.rng import uniform
from uavbridge.sim.targets import draw_waypoint
from uavbridge.sim.vehicle import (
    L_MODEL,
    L_VMAX,
    L_VMIN,
    MODEL_POINT_MASS,
    S_ALT,
    S_PSI,
    S_V,
    S_W,
    S_X,
    S_Y,
    norm2,
    wrap_angle,
)


@jit(inline="always")
def _box_gap(x, y, x0, x1, y0, y1):
    """Distance from a point to an axis-aligned box (0 inside)."""
    dx = max(x0 - x, 0.0, x - x1)
    dy = max(y0 - y, 0.0, y - y1)
    return norm2(dx, dy)


@jit
def _draw_target_set(key, c, P, sep, tgt):
    """Start positions of all targets at once, ``sep`` apart: the best of 64 whole sets
    (one at a time fails when the first lands mid-region; one target takes the first
    draw). Returns the next counter."""
    T = tgt.shape[0]
    pos = np.empty((T, 2))
    best = -1.0
    for _ in range(64):
        gap = math.inf
        for j in range(T):
            pos[j, 0] = uniform(key, c + 2 * j, P[P_TGT_SX0], P[P_TGT_SX1])
            pos[j, 1] = uniform(key, c + 2 * j + 1, P[P_TGT_SY0], P[P_TGT_SY1])
            for q in range(j):
                gap = min(gap, norm2(pos[j, 0] - pos[q, 0], pos[j, 1] - pos[q, 1]))
        c += 2 * T
        if gap > best:
            best = gap
            for j in range(T):
                tgt[j, S_X], tgt[j, S_Y] = pos[j, 0], pos[j, 1]
        if best >= sep:
            break
    return c


@jit
def reset_world(key, P, ulim, tlim, route, fixed, uav, tgt, wp, wp_idx, obst, obst_ok):
    """Draw a fresh episode into one env's arrays."""
    N, T, M = uav.shape[0], tgt.shape[0], obst.shape[0]
    c = _draw_target_set(key, 0, P, max(2.0 * P[P_RING_OUT], P[P_TGT_SEP]), tgt)
    for j in range(T):
        tgt[j, S_PSI] = uniform(key, c, -math.pi, math.pi)
        tgt[j, S_ALT] = 0.0
        tgt[j, S_W] = 0.0
        tgt[j, S_V] = 0.0 if P[P_TGT_MODEL] == MODEL_STATIC else 0.5 * (tlim[L_VMIN] + tlim[L_VMAX])
        c += 1
    for j in range(T):
        wp[j, 0], wp[j, 1] = tgt[j, S_X], tgt[j, S_Y]
    for j in range(T):
        wp_idx[j] = 0
        draw_waypoint(key, c, P, route, j, 0, wp)
        c += 32
    nf = fixed.shape[0]
    for m in range(nf):
        obst[m, 0], obst[m, 1], obst[m, 2] = fixed[m, 0], fixed[m, 1], fixed[m, 2]
        obst_ok[m] = True
    clear = P[P_ORND_CLEAR]
    for m in range(nf, M):
        obst_ok[m] = False
        obst[m, 0], obst[m, 1], obst[m, 2] = 0.0, 0.0, 0.0
        if m - nf >= P[P_ORND_N]:
            continue
        for _ in range(64):  # rejection sampling; an obstacle that never fits is absent
            r = uniform(key, c, P[P_ORND_RMIN], P[P_ORND_RMAX])
            x = uniform(key, c + 1, P[P_ORND_X0], P[P_ORND_X1])
            y = uniform(key, c + 2, P[P_ORND_Y0], P[P_ORND_Y1])
            c += 3
            ok = _box_gap(x, y, P[P_UAV_SX0], P[P_UAV_SX1], P[P_UAV_SY0], P[P_UAV_SY1]) > r + clear
            for j in range(T):
                if norm2(x - tgt[j, S_X], y - tgt[j, S_Y]) < r + P[P_RING_OUT] + clear:
                    ok = False
            for q in range(m):
                if obst_ok[q] and norm2(x - obst[q, 0], y - obst[q, 1]) < r + obst[q, 2] + clear:
                    ok = False
            if ok:
                obst[m, 0], obst[m, 1], obst[m, 2] = x, y, r
                obst_ok[m] = True
                break
    ru = P[P_UAV_R]
    sep = max(4.0 * ru, P[P_SPAWN_SEP])
    # Launch line: one cell per UAV along the spawn box's long side, jittered so that
    # neighbours stay `sep` apart (rejection sampling needs many tries when the box is
    # tight); the short side is drawn freely.
    sx0, sx1, sy0, sy1 = P[P_UAV_SX0], P[P_UAV_SX1], P[P_UAV_SY0], P[P_UAV_SY1]
    along_x = sx1 - sx0 >= sy1 - sy0
    lo, span = (sx0, sx1 - sx0) if along_x else (sy0, sy1 - sy0)
    w = span / N
    for i in range(N):
        for _ in range(64):
            if w >= sep:
                a = lo + (i + 0.5) * w + (w - sep) * (uniform(key, c, 0.0, 1.0) - 0.5)
            else:
                a = uniform(key, c, lo, lo + span)
            b = uniform(key, c + 1, sy0, sy1) if along_x else uniform(key, c + 1, sx0, sx1)
            x, y = (a, b) if along_x else (b, a)
            c += 2
            ok = True
            if w < sep:
                for u in range(i):
                    if norm2(x - uav[u, S_X], y - uav[u, S_Y]) < sep:
                        ok = False
            for m in range(M):
                if obst_ok[m] and norm2(x - obst[m, 0], y - obst[m, 1]) < obst[m, 2] + 3.0 * ru:
                    ok = False
            if ok:
                break
        uav[i, S_X], uav[i, S_Y] = x, y
        h = P[P_SPAWN_HEADING]
        uav[i, S_PSI] = uniform(key, c, -math.pi, math.pi) if math.isnan(h) else wrap_angle(h)
        c += 1
        uav[i, S_ALT] = P[P_UAV_ALT]
        # a fixed wing is flying at spawn; a point mass starts at rest, as MPE's agents do
        cruise = 0.5 * (ulim[L_VMIN] + ulim[L_VMAX])
        uav[i, S_V] = 0.0 if ulim[L_MODEL] == MODEL_POINT_MASS else cruise
        uav[i, S_W] = 0.0
