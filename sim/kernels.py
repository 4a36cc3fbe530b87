"""Compiled batch kernels of the env: reset and step, one world per env, parallel over envs.

Randomness is counter-based: every draw is a hash of (seed, env index, episode number,
draw counter), so env ``e`` replays identically at any batch size and after any partial
reset of other envs.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import prange
from uavbridge.sim.apf import apf_force
from uavbridge.sim.jit import jit
from uavbridge.sim.obs_spec import OBS_DIM
from uavbridge.sim.outcome import SUCCESS, TIMEOUT, episode_outcome
from uavbridge.sim.params import (
    MODEL_ROUTE,
    MODEL_RANDOM,
    MODEL_STATIC,
    P_DET_R,
    P_DT,
    P_HOLD,
    P_MAX_STEPS,
    P_ORND_CLEAR,
    P_ORND_N,
    P_ORND_RMAX,
    P_ORND_RMIN,
    P_ORND_X0,
    P_ORND_X1,
    P_ORND_Y0,
    P_ORND_Y1,
    P_R_COL,
    P_R_DET,
    P_R_OOB,
    P_R_STEP,
    P_R_TASK,
    P_RING_OUT,
    P_SPAWN_HEADING,
    P_SPAWN_SEP,
    P_TGT_MODEL,
    P_TGT_RX0,
    P_TGT_RX1,
    P_TGT_RY0,
    P_TGT_RY1,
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
    P_VIEW_HALF,
    P_TGT_SEP,
    P_WITH_FORCE,
    P_WP_R,
    P_XMAX,
    P_XMIN,
    P_YMAX,
    P_YMIN,
)
from uavbridge.sim.vehicle import (
    L_VMAX,
    L_VMIN,
    S_ALT,
    S_PSI,
    S_V,
    S_W,
    S_X,
    S_Y,
    STATE_DIM,
    action_to_setpoint,
    norm2,
    step_one,
    wrap_angle,
)
from uavbridge.sim.world import build_obs, formation_holds, geometry, hazards

_WP_STREAM = 1 << 40  # waypoint draws live far from the reset draws (int64 counters)


@jit(inline="always")
def _mix(x):
    x = x + np.uint64(0x9E3779B97F4A7C15)
    x = (x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    x = (x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return x ^ (x >> np.uint64(31))


@jit(inline="always")
def episode_key(seed, e, ep):
    return _mix(_mix(_mix(np.uint64(seed)) ^ np.uint64(e)) ^ np.uint64(ep))


@jit(inline="always")
def uniform(key, counter, lo, hi):
    u = (_mix(key ^ _mix(np.uint64(counter))) >> np.uint64(11)) * (1.0 / 9007199254740992.0)
    return lo + (hi - lo) * u


@jit(inline="always")
def _box_gap(x, y, x0, x1, y0, y1):
    """Distance from a point to an axis-aligned box (0 inside)."""
    dx = max(x0 - x, 0.0, x - x1)
    dy = max(y0 - y, 0.0, y - y1)
    return norm2(dx, dy)


@jit
def _draw_waypoint(key, counter, P, route, j, idx, wps):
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
        uav[i, S_V] = 0.5 * (ulim[L_VMIN] + ulim[L_VMAX])
        uav[i, S_W] = 0.0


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
            _draw_waypoint(key, _WP_STREAM + step * 1024 + j * 32, P, route, j, wp_idx[j], wp)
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
            # a waypoint never does): near a bound its ring would leave the world. It
            # did in 17 % of s5 episodes, which then took 115 steps against 79 (apf).
            tgt[j, S_X] = min(max(tgt[j, S_X], min(x0, P[P_TGT_RX0])), max(x0, P[P_TGT_RX1]))
            tgt[j, S_Y] = min(max(tgt[j, S_Y], min(y0, P[P_TGT_RY0])), max(y0, P[P_TGT_RY1]))
        tgt[j, S_X] = min(max(tgt[j, S_X], P[P_XMIN]), P[P_XMAX])
        tgt[j, S_Y] = min(max(tgt[j, S_Y], P[P_YMIN]), P[P_YMAX])


class State(NamedTuple):
    """Per-env world state, batch first."""

    uav: np.ndarray        # [E, N, STATE_DIM]
    tgt: np.ndarray        # [E, T, STATE_DIM]
    wp: np.ndarray         # [E, T, 2] current target waypoints
    wp_idx: np.ndarray     # [E, T] waypoints reached so far (route index)
    obst: np.ndarray       # [E, M, 3] x, y, radius
    obst_ok: np.ndarray    # [E, M]
    steps: np.ndarray      # [E] steps into the episode
    hold: np.ndarray       # [E] consecutive steps the formation has held
    episode: np.ndarray    # [E] episode counter (a key of the RNG)
    detected: np.ndarray   # [E, N, T] target seen by UAV this episode
    uav_ok: np.ndarray     # [N] presence masks (all true in the env)
    tgt_ok: np.ndarray     # [T]


class Scratch(NamedTuple):
    """Per-env working tables (see ``world.geometry``)."""

    d_ut: np.ndarray
    d_uu: np.ndarray
    g_uo: np.ndarray
    near: np.ndarray
    fill: np.ndarray
    kin: np.ndarray
    tv: np.ndarray
    idx: np.ndarray
    dist: np.ndarray
    assign: np.ndarray
    bear: np.ndarray
    rank: np.ndarray
    count: np.ndarray
    pair_d: np.ndarray
    pair_k: np.ndarray
    collided: np.ndarray
    outside: np.ndarray


class Out(NamedTuple):
    """What one call returns (double-buffered by the env)."""

    obs: np.ndarray
    force: np.ndarray
    reward: np.ndarray
    done: np.ndarray
    success: np.ndarray
    collision: np.ndarray
    outside: np.ndarray
    truncated: np.ndarray
    ep_len: np.ndarray
    final_obs: np.ndarray
    final_force: np.ndarray


def alloc(E: int, N: int, T: int, M: int) -> tuple[State, Scratch, tuple[Out, Out]]:
    f, i, b = np.float64, np.int64, np.bool_
    st = State(np.zeros((E, N, STATE_DIM)), np.zeros((E, T, STATE_DIM)), np.zeros((E, T, 2)),
               np.zeros((E, T), i), np.zeros((E, M, 3)), np.zeros((E, M), b), np.zeros(E, i),
               np.zeros(E, i), np.full(E, -1, i), np.zeros((E, N, T), b), np.ones(N, b),
               np.ones(T, b))
    sc = Scratch(np.zeros((E, N, T)), np.zeros((E, N, N)), np.zeros((E, N, M)),
                 np.zeros((E, N), i), np.zeros((E, T), i), np.zeros((E, N, 4)),
                 np.zeros((E, T, 2)), np.zeros((E, 8), i), np.zeros((E, 8)), np.full((E, N), -1, i),
                 np.zeros((E, N), f), np.zeros((E, N), i), np.zeros((E, T), i),
                 np.zeros((E, N * T)), np.zeros((E, N * T), i), np.zeros((E, N), b),
                 np.zeros((E, N), b))

    def out() -> Out:
        f32 = np.float32
        return Out(np.zeros((E, N, OBS_DIM), f32), np.zeros((E, N, 2), f32), np.zeros((E, N), f32),
                   np.zeros(E, b), np.zeros(E, b), np.zeros(E, b), np.zeros(E, b), np.zeros(E, b),
                   np.zeros(E, i), np.zeros((E, N, OBS_DIM), f32), np.zeros((E, N, 2), f32))
    return st, sc, (out(), out())


@jit(inline="always")
def _geometry(e, P, st, sc):
    geometry(st.uav[e], st.uav_ok, st.tgt[e], st.tgt_ok, st.obst[e], st.obst_ok[e], P,
             sc.d_ut[e], sc.d_uu[e], sc.g_uo[e], sc.near[e], sc.fill[e], sc.kin[e], sc.tv[e])


@jit(inline="always")
def _observe(e, P, st, sc, obs, force):
    """Observation (and, if ``P[P_WITH_FORCE]``, force) of env ``e``; :func:`_geometry`
    must be current."""
    build_obs(st.uav[e], st.uav_ok, st.tgt[e], st.tgt_ok, st.obst[e], st.obst_ok[e], st.hold[e],
              P, sc.d_ut[e], sc.d_uu[e], sc.g_uo[e], sc.fill[e], sc.kin[e], sc.tv[e],
              sc.idx[e], sc.dist[e], obs[e])
    if P[P_WITH_FORCE] == 0.0:
        return
    apf_force(st.uav[e], st.uav_ok, st.tgt[e], st.tgt_ok, st.obst[e], st.obst_ok[e], P,
              sc.d_ut[e], sc.d_uu[e], sc.g_uo[e], sc.near[e], sc.kin[e], sc.tv[e], sc.assign[e],
              sc.bear[e], sc.rank[e], sc.count[e], sc.pair_d[e], sc.pair_k[e], force[e])


@jit(inline="always")
def _new_episode(e, seed, P, ulim, tlim, route, fixed, st, sc, obs, force):
    st.episode[e] += 1
    key = episode_key(seed, e, st.episode[e])
    reset_world(key, P, ulim, tlim, route, fixed, st.uav[e], st.tgt[e], st.wp[e], st.wp_idx[e],
                st.obst[e], st.obst_ok[e])
    st.steps[e] = 0
    st.hold[e] = 0
    st.detected[e, :, :] = False
    sc.assign[e, :] = -1  # the field's allocation hysteresis starts afresh
    _geometry(e, P, st, sc)
    _observe(e, P, st, sc, obs, force)


# Each kernel comes twice: a parallel one for big batches and a serial one for small
# ones, where waking the thread pool costs more than the work (and, on a busy machine,
# waits for a core).
PARALLEL_MIN_ENVS = 256
# The parallel kernels hand out envs in chunks of this many: a compiled call takes the
# State/Scratch/Out tuples by value (dozens of array structs), once per chunk, not per env.
CHUNK = 32


@jit
def _reset_envs(lo, hi, mask, seed, P, ulim, tlim, route, fixed, st, sc, out):
    for e in range(lo, hi):
        if mask[e]:
            _new_episode(e, seed, P, ulim, tlim, route, fixed, st, sc, out.obs, out.force)


@jit(inline="always")
def _chunk(c, E):
    return c * CHUNK, min(c * CHUNK + CHUNK, E)


@jit(parallel=True)
def reset_parallel(mask, seed, P, ulim, tlim, route, fixed, st, sc, out):
    # The body lives in a function: numba's parfors lose writes made through
    # NamedTuple fields directly inside a prange loop.
    for c in prange((mask.shape[0] + CHUNK - 1) // CHUNK):
        lo, hi = _chunk(c, mask.shape[0])
        _reset_envs(lo, hi, mask, seed, P, ulim, tlim, route, fixed, st, sc, out)


@jit
def reset_serial(mask, seed, P, ulim, tlim, route, fixed, st, sc, out):
    _reset_envs(0, st.uav.shape[0], mask, seed, P, ulim, tlim, route, fixed, st, sc, out)


@jit(inline="always")
def _step_env(e, actions, seed, P, ulim, tlim, route, fixed, st, sc, out):
    dt = P[P_DT]
    N, T = st.uav.shape[1], st.tgt.shape[1]
    uav, tgt = st.uav[e], st.tgt[e]
    for i in range(N):
        psi_c, v_c = action_to_setpoint(actions[e, i, 0], actions[e, i, 1], uav[i, S_PSI], ulim)
        step_one(uav[i], psi_c, v_c, P[P_UAV_ALT], ulim, dt)
    move_targets(episode_key(seed, e, st.episode[e]), st.steps[e], P, tlim, route, tgt,
                  st.wp[e], st.wp_idx[e])
    st.steps[e] += 1
    _geometry(e, P, st, sc)
    hazards(uav, st.uav_ok, st.obst_ok[e], P, sc.d_uu[e], sc.g_uo[e], sc.collided[e],
            sc.outside[e])
    any_col, any_out = False, False
    for i in range(N):
        any_col |= sc.collided[e, i]
        any_out |= sc.outside[e, i]
    if formation_holds(uav, st.uav_ok, tgt, st.tgt_ok, P, sc.d_ut[e], sc.near[e], sc.fill[e],
                       sc.bear[e]):
        st.hold[e] += 1
    else:
        st.hold[e] = 0
    outcome = episode_outcome(st.hold[e], P[P_HOLD], any_col, any_out, st.steps[e], P[P_MAX_STEPS])
    ok = outcome == SUCCESS
    for i in range(N):
        r = P[P_R_STEP]
        for j in range(T):
            if st.detected[e, i, j] or sc.d_ut[e, i, j] > P[P_DET_R]:
                continue
            b = math.atan2(tgt[j, S_Y] - uav[i, S_Y], tgt[j, S_X] - uav[i, S_X])
            if abs(wrap_angle(b - uav[i, S_PSI])) <= P[P_VIEW_HALF]:
                st.detected[e, i, j] = True
                r += P[P_R_DET]
        if sc.collided[e, i]:
            r += P[P_R_COL]
        if sc.outside[e, i]:
            r += P[P_R_OOB]
        if ok:
            r += P[P_R_TASK]
        out.reward[e, i] = r
    trunc = outcome == TIMEOUT
    out.success[e] = ok
    out.collision[e] = any_col
    out.outside[e] = any_out
    out.truncated[e] = trunc
    done = ok or any_col or any_out or trunc
    out.done[e] = done
    out.ep_len[e] = st.steps[e]
    _observe(e, P, st, sc, out.obs, out.force)
    if done:
        out.final_obs[e] = out.obs[e]
        out.final_force[e] = out.force[e]
        _new_episode(e, seed, P, ulim, tlim, route, fixed, st, sc, out.obs, out.force)


@jit
def _step_envs(lo, hi, actions, seed, P, ulim, tlim, route, fixed, st, sc, out):
    for e in range(lo, hi):
        _step_env(e, actions, seed, P, ulim, tlim, route, fixed, st, sc, out)


@jit(parallel=True)
def step_parallel(actions, seed, P, ulim, tlim, route, fixed, st, sc, out):
    E = actions.shape[0]  # chunks, each in a function (see reset_parallel)
    for c in prange((E + CHUNK - 1) // CHUNK):
        lo, hi = _chunk(c, E)
        _step_envs(lo, hi, actions, seed, P, ulim, tlim, route, fixed, st, sc, out)


@jit
def step_serial(actions, seed, P, ulim, tlim, route, fixed, st, sc, out):
    _step_envs(0, st.uav.shape[0], actions, seed, P, ulim, tlim, route, fixed, st, sc, out)
