"""Compiled batch kernels of the env: reset and step, one world per env, parallel over envs.

Randomness is counter-based: every draw is a hash of (seed, env index, episode number,
draw counter), so env ``e`` replays identically at any batch size and after any partial
reset of other envs.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from uavbridge.sim.apf import apf_force
from uavbridge.sim.params import (
    MODEL_RANDOM, MODEL_ROUTE, MODEL_STATIC, P_DET_R, P_DT, P_HOLD, P_MAX_STEPS, P_ORND_CLEAR,
    P_ORND_N, P_ORND_RMAX, P_ORND_RMIN, P_ORND_X0, P_ORND_X1, P_ORND_Y0, P_ORND_Y1, P_R_COL,
    P_R_DET, P_R_OOB, P_R_STEP, P_R_TASK, P_RING_OUT, P_SPAWN_HEADING, P_SPAWN_SEP, P_TGT_MODEL, P_TGT_RX0,
    P_TGT_RX1, P_TGT_RY0, P_TGT_RY1, P_TGT_SX0, P_TGT_SX1, P_TGT_SY0, P_TGT_SY1, P_UAV_ALT,
    P_UAV_R, P_UAV_SX0, P_UAV_SX1, P_UAV_SY0, P_UAV_SY1, P_VIEW_HALF, P_WP_R, P_XMAX, P_XMIN,
    P_YMAX, P_YMIN,
)
from uavbridge.sim.vehicle import (
    L_VMAX, L_VMIN, S_ALT, S_PSI, S_V, S_W, S_X, S_Y, action_to_setpoint, step_one, wrap_angle,
)
from uavbridge.sim.world import build_obs, formation_holds, geometry, hazards

_WP_STREAM = 1 << 40  # waypoint draws live far from the reset draws (int64 counters)


@njit(cache=True, inline="always")
def _mix(x):
    x = x + np.uint64(0x9E3779B97F4A7C15)
    x = (x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    x = (x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return x ^ (x >> np.uint64(31))


@njit(cache=True, inline="always")
def episode_key(seed, e, ep):
    return _mix(_mix(_mix(np.uint64(seed)) ^ np.uint64(e)) ^ np.uint64(ep))


@njit(cache=True, inline="always")
def uniform(key, counter, lo, hi):
    u = (_mix(key ^ _mix(np.uint64(counter))) >> np.uint64(11)) * (1.0 / 9007199254740992.0)
    return lo + (hi - lo) * u


@njit(cache=True, inline="always")
def _box_gap(x, y, x0, x1, y0, y1):
    """Distance from a point to an axis-aligned box (0 inside)."""
    dx = max(x0 - x, 0.0, x - x1)
    dy = max(y0 - y, 0.0, y - y1)
    return math.hypot(dx, dy)


@njit(cache=True)
def _draw_waypoint(key, counter, P, route, j, idx, wps):
    """Next waypoint of target ``j`` into ``wps[j]``. Random waypoints keep two ring radii
    from the other targets' waypoints when they can, so rings rarely overlap."""
    if P[P_TGT_MODEL] == MODEL_ROUTE:
        wps[j, 0], wps[j, 1] = route[idx % route.shape[0], 0], route[idx % route.shape[0], 1]
        return
    sep = 2.0 * P[P_RING_OUT]
    for t in range(16):
        x = uniform(key, counter + 2 * t, P[P_TGT_RX0], P[P_TGT_RX1])
        y = uniform(key, counter + 2 * t + 1, P[P_TGT_RY0], P[P_TGT_RY1])
        ok = True
        for q in range(wps.shape[0]):
            if q != j and math.hypot(x - wps[q, 0], y - wps[q, 1]) < sep:
                ok = False
        if ok:
            break
    wps[j, 0], wps[j, 1] = x, y


@njit(cache=True)
def reset_world(key, P, ulim, tlim, route, fixed, uav, tgt, wp, wp_idx, obst, obst_ok):
    """Draw a fresh episode into one env's arrays."""
    N, T, M = uav.shape[0], tgt.shape[0], obst.shape[0]
    c = 0
    sep = 2.0 * P[P_RING_OUT]
    for j in range(T):
        for _ in range(32):  # targets start two ring radii apart when they can
            x = uniform(key, c, P[P_TGT_SX0], P[P_TGT_SX1])
            y = uniform(key, c + 1, P[P_TGT_SY0], P[P_TGT_SY1])
            c += 2
            ok = True
            for q in range(j):
                if math.hypot(x - tgt[q, S_X], y - tgt[q, S_Y]) < sep:
                    ok = False
            if ok:
                break
        tgt[j, S_X], tgt[j, S_Y] = x, y
        tgt[j, S_PSI] = uniform(key, c, -math.pi, math.pi)
        tgt[j, S_ALT] = 0.0
        tgt[j, S_W] = 0.0
        tgt[j, S_V] = 0.0 if P[P_TGT_MODEL] == MODEL_STATIC else 0.5 * (tlim[L_VMIN] + tlim[L_VMAX])
        c += 1
    for j in range(T):
        wp[j, 0], wp[j, 1] = tgt[j, S_X], tgt[j, S_Y]
    for j in range(T):
        wp_idx[j] = 0
        _draw_waypoint(key, c, P, route, j, 0, wp)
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
                if math.hypot(x - tgt[j, S_X], y - tgt[j, S_Y]) < r + P[P_RING_OUT] + clear:
                    ok = False
            for q in range(m):
                if obst_ok[q] and math.hypot(x - obst[q, 0], y - obst[q, 1]) < r + obst[q, 2] + clear:
                    ok = False
            if ok:
                obst[m, 0], obst[m, 1], obst[m, 2] = x, y, r
                obst_ok[m] = True
                break
    ru = P[P_UAV_R]
    for i in range(N):
        for _ in range(64):
            x = uniform(key, c, P[P_UAV_SX0], P[P_UAV_SX1])
            y = uniform(key, c + 1, P[P_UAV_SY0], P[P_UAV_SY1])
            c += 2
            ok = True
            for l in range(i):
                if math.hypot(x - uav[l, S_X], y - uav[l, S_Y]) < max(4.0 * ru, P[P_SPAWN_SEP]):
                    ok = False
            for m in range(M):
                if obst_ok[m] and math.hypot(x - obst[m, 0], y - obst[m, 1]) < obst[m, 2] + 3.0 * ru:
                    ok = False
            if ok:
                break
        uav[i, S_X], uav[i, S_Y] = x, y
        h = P[P_SPAWN_HEADING]
        uav[i, S_PSI] = uniform(key, c, -math.pi, math.pi) if math.isnan(h) else wrap_angle(h)
        c += 1
        uav[i, S_ALT] = P[P_UAV_ALT]
        uav[i, S_V] = 0.5 * (ulim[L_VMIN] + ulim[L_VMAX])
        uav[i, S_W] = 0.0


@njit(cache=True)
def _move_targets(key, step, P, tlim, route, tgt, wp, wp_idx):
    if P[P_TGT_MODEL] == MODEL_STATIC:
        return
    dt = P[P_DT]
    for j in range(tgt.shape[0]):
        if math.hypot(wp[j, 0] - tgt[j, S_X], wp[j, 1] - tgt[j, S_Y]) < P[P_WP_R]:
            wp_idx[j] += 1
            _draw_waypoint(key, _WP_STREAM + step * 1024 + j * 32, P, route, j, wp_idx[j], wp)
        psi = math.atan2(wp[j, 1] - tgt[j, S_Y], wp[j, 0] - tgt[j, S_X])
        step_one(tgt[j], psi, tlim[L_VMAX], 0.0, tlim, dt)
        tgt[j, S_X] = min(max(tgt[j, S_X], P[P_XMIN]), P[P_XMAX])
        tgt[j, S_Y] = min(max(tgt[j, S_Y], P[P_YMIN]), P[P_YMAX])


@njit(cache=True)
def _observe(e, P, uav, uav_ok, tgt, tgt_ok, obst, obst_ok, hold, d_ut, d_uu, g_uo, near, fill,
             assign, bear, obs, force):
    geometry(uav[e], uav_ok, tgt[e], tgt_ok, obst[e], obst_ok[e], P, d_ut[e], d_uu[e], g_uo[e],
             near[e], fill[e])
    build_obs(uav[e], uav_ok, tgt[e], tgt_ok, obst[e], obst_ok[e], hold[e], P, d_ut[e], d_uu[e],
              g_uo[e], fill[e], obs[e])
    apf_force(uav[e], uav_ok, tgt[e], tgt_ok, obst[e], obst_ok[e], P, d_ut[e], d_uu[e], g_uo[e],
              assign[e], bear[e], force[e])


@njit(cache=True, parallel=True)
def reset_kernel(mask, seed, P, ulim, tlim, route, fixed, uav, tgt, wp, wp_idx, obst, obst_ok,
                 steps, hold, episode, detected, uav_ok, tgt_ok, d_ut, d_uu, g_uo, near, fill,
                 assign, bear, obs, force):
    for e in prange(uav.shape[0]):
        if not mask[e]:
            continue
        episode[e] += 1
        key = episode_key(seed, e, episode[e])
        reset_world(key, P, ulim, tlim, route, fixed, uav[e], tgt[e], wp[e], wp_idx[e], obst[e],
                    obst_ok[e])
        steps[e] = 0
        hold[e] = 0
        detected[e, :, :] = False
        _observe(e, P, uav, uav_ok, tgt, tgt_ok, obst, obst_ok, hold, d_ut, d_uu, g_uo, near,
                 fill, assign, bear, obs, force)


@njit(cache=True, parallel=True)
def step_kernel(actions, seed, P, ulim, tlim, route, fixed, uav, tgt, wp, wp_idx, obst, obst_ok,
                steps, hold, episode, detected, uav_ok, tgt_ok, d_ut, d_uu, g_uo, near, fill,
                assign, bear, obs, force, reward, done, success, collision, outside_any,
                truncated, ep_len, final_obs, final_force, collided, outside):
    dt = P[P_DT]
    N, T = uav.shape[1], tgt.shape[1]
    for e in prange(uav.shape[0]):
        key = episode_key(seed, e, episode[e])
        for i in range(N):
            psi_c, v_c = action_to_setpoint(actions[e, i, 0], actions[e, i, 1], uav[e, i, S_PSI], ulim)
            step_one(uav[e, i], psi_c, v_c, P[P_UAV_ALT], ulim, dt)
        _move_targets(key, steps[e], P, tlim, route, tgt[e], wp[e], wp_idx[e])
        steps[e] += 1
        geometry(uav[e], uav_ok, tgt[e], tgt_ok, obst[e], obst_ok[e], P, d_ut[e], d_uu[e],
                 g_uo[e], near[e], fill[e])
        hazards(uav[e], uav_ok, obst_ok[e], P, d_uu[e], g_uo[e], collided[e], outside[e])
        any_col, any_out = False, False
        for i in range(N):
            any_col |= collided[e, i]
            any_out |= outside[e, i]
        if formation_holds(uav[e], uav_ok, tgt[e], tgt_ok, P, d_ut[e], near[e], fill[e], bear[e]):
            hold[e] += 1
        else:
            hold[e] = 0
        ok = hold[e] >= P[P_HOLD] and not any_col and not any_out
        for i in range(N):
            r = P[P_R_STEP]
            psi = uav[e, i, S_PSI]
            for j in range(T):
                if detected[e, i, j] or d_ut[e, i, j] > P[P_DET_R]:
                    continue
                b = math.atan2(tgt[e, j, S_Y] - uav[e, i, S_Y], tgt[e, j, S_X] - uav[e, i, S_X])
                if abs(wrap_angle(b - psi)) <= P[P_VIEW_HALF]:
                    detected[e, i, j] = True
                    r += P[P_R_DET]
            if collided[e, i]:
                r += P[P_R_COL]
            if outside[e, i]:
                r += P[P_R_OOB]
            if ok:
                r += P[P_R_TASK]
            reward[e, i] = r
        trunc = steps[e] >= P[P_MAX_STEPS] and not ok and not any_col and not any_out
        success[e] = ok
        collision[e] = any_col
        outside_any[e] = any_out
        truncated[e] = trunc
        done[e] = ok or any_col or any_out or trunc
        ep_len[e] = steps[e]
        _observe(e, P, uav, uav_ok, tgt, tgt_ok, obst, obst_ok, hold, d_ut, d_uu, g_uo, near,
                 fill, assign, bear, obs, force)
        if done[e]:
            final_obs[e] = obs[e]
            final_force[e] = force[e]
            episode[e] += 1
            key = episode_key(seed, e, episode[e])
            reset_world(key, P, ulim, tlim, route, fixed, uav[e], tgt[e], wp[e], wp_idx[e],
                        obst[e], obst_ok[e])
            steps[e] = 0
            hold[e] = 0
            detected[e, :, :] = False
            _observe(e, P, uav, uav_ok, tgt, tgt_ok, obst, obst_ok, hold, d_ut, d_uu, g_uo,
                     near, fill, assign, bear, obs, force)
