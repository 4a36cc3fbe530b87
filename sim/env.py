"""The vectorized multi-UAV environment: ``E`` envs × ``N`` UAVs, batch first, numpy.

    env = UavEnv("s4", num_envs=1024, seed=0)
    obs = env.reset()                        # [E, N, OBS_DIM] float32
    obs, reward, done, info = env.step(act)  # act [E, N, 2] in [-1, 1]

Finished envs reset automatically inside ``step``: the returned ``obs`` of a done env is
the first observation of its next episode and ``info["final_obs"]`` holds the last one.
``info`` (arrays of shape [E]) has ``success``, ``collision``, ``out_of_bounds``,
``truncated`` (step limit) and ``steps`` (the episode's step count; at success that is its
*step cost*), plus ``force`` [E, N, 2] — the potential-field force of the state ``obs``
describes (MCDDPG's Critic2) — and ``final_force``.

Returned arrays are the env's own buffers, double-buffered for speed: the result of one
call stays valid through the next call and is overwritten by the one after. ``.copy()``
what you keep longer (a replay buffer copies anyway).

Rewards follow the paper's Table II per UAV: ``step`` each step, ``target_detection`` the
first time a UAV sees a target (inside ``detection_radius`` and ``view_angle``),
``collision`` / ``out_of_bounds`` for the UAVs concerned (the episode then ends, failed),
``task_completion`` to every UAV on success. The success test is in ``sim/world.py``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uavbridge.mission import Mission, load_mission
from uavbridge.sim import kernels
from uavbridge.sim.obs_spec import OBS_DIM
from uavbridge.sim.params import Packed, pack
from uavbridge.sim.vehicle import ACTION_DIM, S_PSI, S_V, S_X, S_Y, STATE_DIM


@dataclass
class _Out:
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

    @classmethod
    def alloc(cls, E: int, N: int) -> _Out:
        return cls(obs=np.zeros((E, N, OBS_DIM), np.float32), force=np.zeros((E, N, 2), np.float32),
                   reward=np.zeros((E, N), np.float32), done=np.zeros(E, bool),
                   success=np.zeros(E, bool), collision=np.zeros(E, bool),
                   outside=np.zeros(E, bool), truncated=np.zeros(E, bool),
                   ep_len=np.zeros(E, np.int64), final_obs=np.zeros((E, N, OBS_DIM), np.float32),
                   final_force=np.zeros((E, N, 2), np.float32))


class UavEnv:
    """See the module docstring. ``seed`` defaults to the mission's."""

    def __init__(self, mission: Mission | str, num_envs: int = 1, seed: int | None = None):
        if num_envs < 1:
            raise ValueError(f"num_envs must be ≥ 1, got {num_envs}")
        self.mission = load_mission(mission) if isinstance(mission, str) else mission
        self.packed: Packed = pack(self.mission)
        self.num_envs = E = num_envs
        self.seed = int(self.mission.seed if seed is None else seed)
        pk = self.packed
        self.num_uavs = N = pk.n_uavs
        self.num_targets = T = pk.n_targets
        self.num_obstacles = M = pk.n_obstacles
        self.obs_dim, self.action_dim = OBS_DIM, ACTION_DIM
        self.state_dim = 5 * N + 4 * T + 4 * M + 1
        self.uav = np.zeros((E, N, STATE_DIM))
        self.tgt = np.zeros((E, T, STATE_DIM))
        self.obst = np.zeros((E, M, 3))
        self.obst_ok = np.zeros((E, M), bool)
        self._wp = np.zeros((E, T, 2))
        self._wp_idx = np.zeros((E, T), np.int64)
        self.steps = np.zeros(E, np.int64)
        self.hold = np.zeros(E, np.int64)
        self.episode = np.full(E, -1, np.int64)
        self._detected = np.zeros((E, N, T), bool)
        self._uav_ok = np.ones(N, bool)
        self._tgt_ok = np.ones(T, bool)
        self._d_ut = np.zeros((E, N, T))
        self._d_uu = np.zeros((E, N, N))
        self._g_uo = np.zeros((E, N, M))
        self._near = np.zeros((E, N), np.int64)
        self._fill = np.zeros((E, T), np.int64)
        self._assign = np.zeros((E, N), np.int64)
        self._bear = np.zeros((E, N))
        self._collided = np.zeros((E, N), bool)
        self._outside = np.zeros((E, N), bool)
        self._bufs = (_Out.alloc(E, N), _Out.alloc(E, N))
        self._cur = 0
        self.reset()

    # -- kernel plumbing -----------------------------------------------------------------
    def _world_args(self) -> tuple:
        pk = self.packed
        return (np.uint64(self.seed), pk.P, pk.uav_lim, pk.tgt_lim, pk.route, pk.fixed_obstacles,
                self.uav, self.tgt, self._wp, self._wp_idx, self.obst, self.obst_ok, self.steps,
                self.hold, self.episode, self._detected, self._uav_ok, self._tgt_ok, self._d_ut,
                self._d_uu, self._g_uo, self._near, self._fill, self._assign, self._bear)

    def _next(self) -> _Out:
        self._cur ^= 1
        return self._bufs[self._cur]

    # -- public API ----------------------------------------------------------------------
    def reset(self, mask: np.ndarray | None = None) -> np.ndarray:
        """Start new episodes in the envs where ``mask`` [E] is true (all if None)."""
        if mask is None:
            mask = np.ones(self.num_envs, bool)
        mask = np.asarray(mask, bool)
        if mask.shape != (self.num_envs,):
            raise ValueError(f"mask must have shape ({self.num_envs},), got {mask.shape}")
        prev, out = self._bufs[self._cur], self._next()
        np.copyto(out.obs, prev.obs)
        np.copyto(out.force, prev.force)
        kernels.reset_kernel(mask, *self._world_args(), out.obs, out.force)
        return out.obs

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict]:
        a = np.asarray(actions, dtype=np.float32)
        if a.shape != (self.num_envs, self.num_uavs, ACTION_DIM):
            raise ValueError(f"actions must have shape {(self.num_envs, self.num_uavs, ACTION_DIM)}"
                             f", got {a.shape}")
        if not np.isfinite(a).all():
            raise ValueError("actions contain NaN or infinity")
        o = self._next()
        kernels.step_kernel(a, *self._world_args(), o.obs, o.force, o.reward, o.done, o.success,
                            o.collision, o.outside, o.truncated, o.ep_len, o.final_obs,
                            o.final_force, self._collided, self._outside)
        info = {"success": o.success, "collision": o.collision, "out_of_bounds": o.outside,
                "truncated": o.truncated, "steps": o.ep_len, "force": o.force,
                "final_obs": o.final_obs, "final_force": o.final_force}
        return o.obs, o.reward, o.done, info

    @property
    def force(self) -> np.ndarray:
        """Potential-field force [E, N, 2] of the current state (what ``obs`` describes)."""
        return self._bufs[self._cur].force

    @property
    def obs(self) -> np.ndarray:
        return self._bufs[self._cur].obs

    def state(self) -> np.ndarray:
        """Global state [E, state_dim] for centralized critics: per UAV x, y, cos ψ, sin ψ,
        v (lengths / L, speeds / uav max_speed); per target x, y, vx, vy; per obstacle
        x, y, radius, present; the formation's hold progress."""
        P = self.packed.P
        from uavbridge.sim.params import P_CX, P_CY, P_HOLD, P_L, P_UAV_VMAX
        L, vmax, c = P[P_L], P[P_UAV_VMAX], np.array([P[P_CX], P[P_CY]])
        u, t = self.uav, self.tgt
        parts = [
            ((u[..., [S_X, S_Y]] - c) / L).reshape(self.num_envs, -1),
            np.stack([np.cos(u[..., S_PSI]), np.sin(u[..., S_PSI]), u[..., S_V] / vmax],
                     -1).reshape(self.num_envs, -1),
            ((t[..., [S_X, S_Y]] - c) / L).reshape(self.num_envs, -1),
            (np.stack([np.cos(t[..., S_PSI]), np.sin(t[..., S_PSI])], -1)
             * (t[..., S_V:S_V + 1] / vmax)).reshape(self.num_envs, -1),
            np.concatenate([(self.obst[..., :2] - c) / L, self.obst[..., 2:] / L,
                            self.obst_ok[..., None]], -1).reshape(self.num_envs, -1),
            np.minimum(self.hold / P[P_HOLD], 1.0)[:, None],
        ]
        return np.concatenate(parts, axis=1).astype(np.float32)
