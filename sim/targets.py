"""Target motion: waypoints (a route, or random ones kept apart) and one step along them."""

from __future__ import annotations

import math

from uavbridge.sim.jit import jit
from uavbridge.sim.params import (
    MODEL_RANDOM,
    MODEL_ROUTE,
    MODEL_STATIC,
    P_DT,
    P_RING_OUT,
    P_TGT_MODEL,
    P_TGT_RX0,
    P_TGT_RX1,
    P_TGT_RY0,
    P_TGT_RY1,
    P_TGT_SEP,
    P_WP_R,
    P_XMAX,
    P_XMIN,
    P_YMAX,
    P_YMIN,
)
from uavbridge.sim.rng import uniform
from uavbridge.sim.vehicle import L_VMAX, S_PSI, S_X, S_Y, norm2, step_one

_WP_STREAM = 1 << 40  # waypoint draws live far from the reset draws (int64 counters)


@jit
def draw_waypoint(key, counter, P, route, j, idx, wps):
    """Next waypoint of target ``j`` into ``wps[j]``. Random waypoints keep two ring radii
    (or the motion's ``separation``, if larger) from the other targets' waypoints when they
    can, so rings rarely overlap."""
    if P[P_TGT_MODEL] == MODEL_ROUTE:
        wps[j, 0], wps[j, 1] = route[idx % route.shape[0], 0], route[idx % route.shape[0], 1]
        return
    sep = max(2.0 * P[P_RING_OUT], P[P_TGT_SEP])
    for t in range(16):
        x = uniform(key, counter + 2 * t, P[P_TGT_RX0], P[P_TGT_RX1])
        y = uniform(key, counter + 2 * t + 1, P[P_TGT_RY0], P[P_TGT_RY1])
        ok = True
        for q in range(wps.shape[0]):
            if q != j and norm2(x - wps[q, 0], y - wps[q, 1]) < sep:
                ok = False
        if ok:
            break
    wps[j, 0], wps[j, 1] = x, y


@jit
def move_targets(key, step, P, tlim, route, tgt, wp, wp_idx):
    """Advance one world's targets by one step along their motion model (waypoints drawn
    from ``key``, the world's :func:`episode_key`)."""
    if P[P_TGT_MODEL] == MODEL_STATIC:
        return
    dt = P[P_DT]
    for j in range(tgt.shape[0]):
        if norm2(wp[j, 0] - tgt[j, S_X], wp[j, 1] - tgt[j, S_Y]) < P[P_WP_R]:
            wp_idx[j] += 1
            draw_waypoint(key, _WP_STREAM + step * 1024 + j * 32, P, route, j, wp_idx[j], wp)
        dx, dy = wp[j, 0] - tgt[j, S_X], wp[j, 1] - tgt[j, S_Y]
        d = norm2(dx, dy)
        ux, uy = (dx / d, dy / d) if d > 1e-9 else (0.0, 0.0)
        v = tlim[L_VMAX]
        sep = P[P_TGT_SEP]
        if sep > 0.0:
            # Steer away from targets nearer than `sep`: the push outweighs the pull of
            # the waypoint once the gap is under 3/4 of `sep`, so head-on targets stop
            # (or slide past) near that gap instead of driving through each other's rings.
            for q in range(tgt.shape[0]):
                if q != j:
                    ex, ey = tgt[j, S_X] - tgt[q, S_X], tgt[j, S_Y] - tgt[q, S_Y]
                    g = norm2(ex, ey)
                    if g < sep:
                        k = 4.0 * (sep - g) / (sep * max(g, 1e-9))
                        ux, uy = ux + k * ex, uy + k * ey
            v *= min(norm2(ux, uy), 1.0)
        psi = math.atan2(uy, ux) if norm2(ux, uy) > 1e-9 else tgt[j, S_PSI]
        x0, y0 = tgt[j, S_X], tgt[j, S_Y]
        step_one(tgt[j], psi, v, 0.0, tlim, dt)
        if sep > 0.0 and P[P_TGT_MODEL] == MODEL_RANDOM:
            # The push must not carry a target out of its motion region (the pull toward
            # a waypoint never does): near a bound its ring would leave the world.
            tgt[j, S_X] = min(max(tgt[j, S_X], min(x0, P[P_TGT_RX0])), max(x0, P[P_TGT_RX1]))
            tgt[j, S_Y] = min(max(tgt[j, S_Y], min(y0, P[P_TGT_RY0])), max(y0, P[P_TGT_RY1]))
        tgt[j, S_X] = min(max(tgt[j, S_X], P[P_XMIN]), P[P_XMAX])
        tgt[j, S_Y] = min(max(tgt[j, S_Y], P[P_YMIN]), P[P_YMAX])
