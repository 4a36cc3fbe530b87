"""The env's arrays: world state, per-env scratch tables and the double-buffered outputs."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from uavbridge.sim.obs_spec import OBS_DIM
from uavbridge.sim.vehicle import STATE_DIM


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
    cmd: np.ndarray        # [E, N, 2] this decision's setpoints: heading rad, speed u/s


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
                 np.zeros((E, N), b), np.zeros((E, N, 2)))

    def out() -> Out:
        f32 = np.float32
        return Out(np.zeros((E, N, OBS_DIM), f32), np.zeros((E, N, 2), f32), np.zeros((E, N), f32),
                   np.zeros(E, b), np.zeros(E, b), np.zeros(E, b), np.zeros(E, b), np.zeros(E, b),
                   np.zeros(E, i), np.zeros((E, N, OBS_DIM), f32), np.zeros((E, N, 2), f32))
    return st, sc, (out(), out())
