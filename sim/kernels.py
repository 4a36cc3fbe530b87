"""Compiled batch kernels of the env: reset and step, one world per env, parallel over envs."""

from __future__ import annotations

import math

from numba import prange
from uavbridge.sim.apf import apf_force
from uavbridge.sim.jit import jit
from uavbridge.sim.env_vehicle import CF_GROUND, CF_NSUB, CF_ON, real_fly, real_reset, real_sense
from uavbridge.sim.outcome import (
    COLLISION,
    OUT_OF_BOUNDS,
    RUNNING,
    SUCCESS,
    TIMEOUT,
    episode_outcome,
)
from uavbridge.sim.params import (
    P_DET_R,
    P_DT,
    P_FAIL_CONTINUES,
    P_HOLD,
    P_MAX_STEPS,
    P_R_COL,
    P_R_DET,
    P_R_FAIL,
    P_R_OOB,
    P_R_STEP,
    P_R_TASK,
    P_UAV_ALT,
    P_VIEW_HALF,
    P_WITH_FORCE,
)
from uavbridge.sim.rng import episode_key
from uavbridge.sim.shield import KN_WE, KN_WN, shield_world
from uavbridge.sim.spawn import reset_world
from uavbridge.sim.state import alloc
from uavbridge.sim.targets import move_targets
from uavbridge.sim.vehicle import (
    L_VMAX, L_VMIN, S_PSI, S_X, S_Y, action_to_setpoint, step_vehicle, wrap_angle,
)
from uavbridge.sim.wind_triangle import airspeed_for
from uavbridge.sim.world import build_obs, formation_holds, geometry, hazards

# Imported from here by the SITL's world and the bridge's world view.
__all__ = ["alloc", "episode_key", "move_targets", "reset_world"]


@jit(inline="always")
def _geometry_of(uav, e, P, st, sc):
    """The tables of env ``e`` with its UAVs at ``uav`` (the true or the sensed states)."""
    geometry(uav, st.uav_ok, st.tgt[e], st.tgt_ok, st.obst[e], st.obst_ok[e], P,
             sc.d_ut[e], sc.d_uu[e], sc.g_uo[e], sc.near[e], sc.fill[e], sc.kin[e], sc.tv[e])


@jit(inline="always")
def _observe_of(uav, e, P, st, sc, obs, force):
    """Observation (and, if ``P[P_WITH_FORCE]``, force) of env ``e`` seeing its UAVs at
    ``uav``; :func:`_geometry_of` of the same ``uav`` must be current."""
    build_obs(uav, st.uav_ok, st.tgt[e], st.tgt_ok, st.obst[e], st.obst_ok[e], st.hold[e],
              P, sc.d_ut[e], sc.d_uu[e], sc.g_uo[e], sc.fill[e], sc.kin[e], sc.tv[e],
              sc.idx[e], sc.dist[e], obs[e])
    if P[P_WITH_FORCE] == 0.0:
        return
    apf_force(uav, st.uav_ok, st.tgt[e], st.tgt_ok, st.obst[e], st.obst_ok[e], P,
              sc.d_ut[e], sc.d_uu[e], sc.g_uo[e], sc.near[e], sc.kin[e], sc.tv[e], sc.assign[e],
              sc.bear[e], sc.rank[e], sc.count[e], sc.pair_d[e], sc.pair_k[e], force[e])


@jit(inline="always")
def _geometry(e, P, st, sc):
    _geometry_of(st.uav[e], e, P, st, sc)


@jit(inline="always")
def _observe(e, P, st, sc, obs, force):
    _observe_of(st.uav[e], e, P, st, sc, obs, force)


@jit(inline="always")
def _observe_sensed(e, P, st, sc, rl, obs, force):
    """The observation of what env ``e``'s UAVs see: the sensed states under the realistic
    vehicle (its tables then describe them), else the true ones (tables already current)."""
    if rl.cfg[CF_ON] != 0.0:
        _geometry_of(rl.sensed[e], e, P, st, sc)
        _observe_of(rl.sensed[e], e, P, st, sc, obs, force)
    else:
        _observe(e, P, st, sc, obs, force)


@jit(inline="always")
def _new_episode(e, seed, P, ulim, tlim, route, fixed, st, sc, rl, obs, force):
    st.episode[e] += 1
    key = episode_key(seed, e, st.episode[e])
    reset_world(key, P, ulim, tlim, route, fixed, st.uav[e], st.tgt[e], st.wp[e], st.wp_idx[e],
                st.obst[e], st.obst_ok[e])
    st.steps[e] = 0
    st.hold[e] = 0
    st.detected[e, :, :] = False
    sc.assign[e, :] = -1  # the field's allocation hysteresis starts afresh
    if rl.cfg[CF_ON] != 0.0:
        real_reset(e, key, st.uav[e], rl)
    else:
        _geometry(e, P, st, sc)
    _observe_sensed(e, P, st, sc, rl, obs, force)


@jit(inline="always")
def _setpoints(e, actions, P, ulim, st, sc, rl, out):
    """Every UAV's setpoint of this decision into ``sc.cmd[e]`` (heading, speed), from its
    action and the heading it senses — on the realistic vehicle the speed through the wind
    triangle when ``CF_GROUND`` is set — then through the safety shield, which sees the
    world as the UAVs sense it."""
    real = rl.cfg[CF_ON] != 0.0
    seen = rl.sensed[e] if real else st.uav[e]
    ground = real and rl.cfg[CF_GROUND] != 0.0
    kin = rl.kin[e] if real else rl.kin[0]  # the ideal step's model does not read it
    for i in range(st.uav.shape[1]):
        psi_c, v_c = action_to_setpoint(actions[e, i, 0], actions[e, i, 1], seen[i, S_PSI], ulim)
        if ground:
            v_c = airspeed_for(psi_c, v_c, kin[i, KN_WE], kin[i, KN_WN], ulim[L_VMIN], ulim[L_VMAX])
        sc.cmd[e, i, 0], sc.cmd[e, i, 1] = psi_c, v_c
    shield_world(seen, kin, st.uav_ok, sc.age[e], st.obst[e], st.obst_ok[e], P, ulim, rl.sq,
                 rl.sk, sc.cmd[e], out.shield_active[e], out.shield_dpsi[e], out.shield_dv[e])


@jit(inline="always")
def _fly(e, P, ulim, st, sc, rl):
    """Every UAV of env ``e`` flies its ``sc.cmd`` for one decision: the realistic vehicle
    (``env_vehicle.real_fly``) or the ideal step of the mission's model
    (``vehicle.step_vehicle``)."""
    if rl.cfg[CF_ON] != 0.0:
        real_fly(e, st.steps[e], st.uav[e], sc.cmd[e], rl)
        return
    uav = st.uav[e]
    for i in range(uav.shape[0]):
        step_vehicle(uav[i], sc.cmd[e, i, 0], sc.cmd[e, i, 1], P[P_UAV_ALT], ulim, P[P_DT])


# Each kernel comes twice: a parallel one for big batches and a serial one for small
# ones, where waking the thread pool costs more than the work (and, on a busy machine,
# waits for a core).
PARALLEL_MIN_ENVS = 256
# The parallel kernels hand out envs in chunks of this many: a compiled call takes the
# State/Scratch/Out tuples by value (dozens of array structs), once per chunk, not per env.
CHUNK = 32


@jit
def _reset_envs(lo, hi, mask, seed, P, ulim, tlim, route, fixed, st, sc, rl, out):
    for e in range(lo, hi):
        if mask[e]:
            _new_episode(e, seed, P, ulim, tlim, route, fixed, st, sc, rl, out.obs, out.force)


@jit(inline="always")
def _chunk(c, E):
    return c * CHUNK, min(c * CHUNK + CHUNK, E)


@jit(parallel=True)
def reset_parallel(mask, seed, P, ulim, tlim, route, fixed, st, sc, rl, out):
    # The body lives in a function: numba's parfors lose writes made through
    # NamedTuple fields directly inside a prange loop.
    for c in prange((mask.shape[0] + CHUNK - 1) // CHUNK):
        lo, hi = _chunk(c, mask.shape[0])
        _reset_envs(lo, hi, mask, seed, P, ulim, tlim, route, fixed, st, sc, rl, out)


@jit
def reset_serial(mask, seed, P, ulim, tlim, route, fixed, st, sc, rl, out):
    _reset_envs(0, st.uav.shape[0], mask, seed, P, ulim, tlim, route, fixed, st, sc, rl, out)


@jit(inline="always")
def _rewards_and_end(e, P, st, sc, out):
    """Rewards of env ``e``'s step, and how the step ends its episode (``rewards:``
    ``on_failure`` and ``failure_penalty``, docs/design.md "Failure semantics");
    :func:`_geometry` and :func:`hazards` must be current. → done."""
    N, T = st.uav.shape[1], st.tgt.shape[1]
    uav, tgt = st.uav[e], st.tgt[e]
    any_col, any_out = False, False
    for i in range(N):
        any_col |= sc.collided[e, i]
        any_out |= sc.outside[e, i]
    if formation_holds(uav, st.uav_ok, tgt, st.tgt_ok, P, sc.d_ut[e], sc.near[e], sc.fill[e],
                       sc.bear[e]):
        st.hold[e] += 1
    else:
        st.hold[e] = 0
    ends = P[P_FAIL_CONTINUES] == 0.0  # does a failure end the episode?
    outcome = episode_outcome(st.hold[e], P[P_HOLD], any_col and ends, any_out and ends,
                              st.steps[e], P[P_MAX_STEPS])
    ok = outcome == SUCCESS
    failed = outcome == COLLISION or outcome == OUT_OF_BOUNDS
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
        if failed:
            r += P[P_R_FAIL]  # the team's episode ends: every UAV pays the escaped cost
        out.reward[e, i] = r
    trunc = outcome == TIMEOUT
    out.success[e] = ok
    out.collision[e] = any_col
    out.outside[e] = any_out
    out.truncated[e] = trunc
    done = outcome != RUNNING
    out.done[e] = done
    return done


@jit(inline="always")
def _step_env(e, actions, seed, P, ulim, tlim, route, fixed, st, sc, rl, out):
    _setpoints(e, actions, P, ulim, st, sc, rl, out)
    _fly(e, P, ulim, st, sc, rl)
    move_targets(episode_key(seed, e, st.episode[e]), st.steps[e], P, tlim, route, st.tgt[e],
                 st.wp[e], st.wp_idx[e])
    st.steps[e] += 1
    _geometry(e, P, st, sc)  # hazards, the formation and rewards on the true state
    hazards(st.uav[e], st.uav_ok, st.obst_ok[e], P, sc.d_uu[e], sc.g_uo[e], sc.collided[e],
            sc.outside[e])
    done = _rewards_and_end(e, P, st, sc, out)
    out.ep_len[e] = st.steps[e]
    if rl.cfg[CF_ON] != 0.0:
        real_sense(e, st.steps[e] * int(rl.cfg[CF_NSUB]), rl)
    _observe_sensed(e, P, st, sc, rl, out.obs, out.force)
    if done:
        out.final_obs[e] = out.obs[e]
        out.final_force[e] = out.force[e]
        _new_episode(e, seed, P, ulim, tlim, route, fixed, st, sc, rl, out.obs, out.force)


@jit
def _step_envs(lo, hi, actions, seed, P, ulim, tlim, route, fixed, st, sc, rl, out):
    for e in range(lo, hi):
        _step_env(e, actions, seed, P, ulim, tlim, route, fixed, st, sc, rl, out)


@jit(parallel=True)
def step_parallel(actions, seed, P, ulim, tlim, route, fixed, st, sc, rl, out):
    E = actions.shape[0]  # chunks, each in a function (see reset_parallel)
    for c in prange((E + CHUNK - 1) // CHUNK):
        lo, hi = _chunk(c, E)
        _step_envs(lo, hi, actions, seed, P, ulim, tlim, route, fixed, st, sc, rl, out)


@jit
def step_serial(actions, seed, P, ulim, tlim, route, fixed, st, sc, rl, out):
    _step_envs(0, st.uav.shape[0], actions, seed, P, ulim, tlim, route, fixed, st, sc, rl, out)
