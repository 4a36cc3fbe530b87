"""The vectorized multi-UAV environment: ``E`` envs × ``N`` UAVs, batch first, numpy.

    env = UavEnv("s4", num_envs=1024, seed=0)   # with_force=True: also info["force"]
    obs = env.reset()                        # [E, N, OBS_DIM] float32
    obs, reward, done, info = env.step(act)  # act [E, N, 2] in [-1, 1]

Finished envs reset automatically inside ``step``: the returned ``obs`` of a done env is
the first observation of its next episode and ``info["final_obs"]`` holds the last one.
``info`` (arrays of shape [E]) has ``success``, ``collision``, ``out_of_bounds``,
``truncated`` (step limit) and ``steps`` (the episode's step count; at success that is its
*step cost*), plus ``force`` [E, N, 2] — the potential-field force of the state ``obs``
describes (MCDDPG's Critic2, the apf expert) — and ``final_force``. The force costs about
a third of a step, so it is opt-in: ``UavEnv(..., with_force=True)``; without it both
stay zero (same episodes, bit for bit).

The safety shield (``sim/shield.py``, on unless ``shield=False``) filters every setpoint
before the vehicles move; ``info["shield_active"]`` [E, N] says which it changed this step,
``info["shield_dpsi"]`` / ``info["shield_dv"]`` [E, N] by how much (rad, u/s).

On the realistic vehicle the observation is led over the expected delays and response lag
(``sim/obs_lead.py``; ``lead=`` sets or turns it off), as the bridge leads its own.

Returned arrays are the env's own buffers, double-buffered for speed: the result of one
call stays valid through the next call and is overwritten by the one after. ``.copy()``
what you keep longer (a replay buffer copies anyway).

Rewards follow the paper's Table II per UAV: ``step`` each step, ``target_detection`` the
first time a UAV sees a target (inside ``detection_radius`` and ``view_angle``),
``collision`` / ``out_of_bounds`` for the UAVs concerned (the episode then ends, failed),
``task_completion`` to every UAV on success. The success test is in ``sim/world.py``.
"""

from __future__ import annotations

import numpy as np
from uavbridge.sim import kernels
from uavbridge.mission_realism import Response, Sensors
from uavbridge.sim.env_vehicle import FIDELITIES, alloc_real
from uavbridge.sim.obs_lead import expected_lead, lead_observation
from uavbridge.sim.obs_spec import OBS_DIM
from uavbridge.sim.realism_params import PROFILES
from uavbridge.sim.params import P_CX, P_CY, P_HOLD, P_L, P_UAV_VMAX, Packed, pack
from uavbridge.sim.state import Out, alloc
from uavbridge.sim.vehicle import ACTION_DIM, S_PSI, S_V, S_X, S_Y
from uavbridge.sim.wind_triangle import SPEEDS

from uavbridge.mission import Mission, load_mission


def effective_fidelity(mission: Mission, fidelity: str) -> str:
    """The vehicle a world flies: the realistic vehicle is a fixed wing, so a point mass
    (p3–p5) has only its one step, whatever was asked."""
    return "env" if mission.uav.model == "point_mass" else fidelity


def world_lead(mission: Mission, fidelity: str, nominal: bool, lead: float | None = None,
               profile: str = "ardupilot") -> tuple[float, float]:
    """(own, target) lead in seconds for this world (``sim/obs_lead.py``). ``None``: the
    own state by the middle of the sensor and link delays (none when ``nominal``) plus
    the response lag — the middle of the roll time constant and half a decision; targets
    by the setpoint's delay; nothing on the ideal step. A number leads the own state by
    that, targets by the setpoint's share (at most the number)."""
    if effective_fidelity(mission, fidelity) != "real":
        auto = (0.0, 0.0)
    else:
        r = mission.uav.response or Response()
        tau = r.px4_roll_tau if profile == "px4" else r.roll_tau
        lag = 0.5 * (tau.min + tau.max) + 0.5 * mission.world.dt
        own, sp = (0.0, 0.0) if nominal else expected_lead(mission.sensors or Sensors())
        auto = (own + lag, sp)
    if lead is None:
        return auto
    return (float(lead), min(float(lead), auto[1]))


class UavEnv:
    """See the module docstring. ``seed`` defaults to the mission's. ``with_force=True``
    also computes the potential-field force (Critic2, the apf expert); otherwise it stays
    zero and a step is about a third cheaper. ``shield=False`` turns the safety shield
    (``sim/shield.py``) off. ``lead``: seconds the own state is led by (``None``: the
    mission's expected delays and response lag, none on the ideal step; ``world_lead``).
    ``speed``: on the realistic vehicle, whether the action's speed is over the ground
    (``"ground"``, through the wind triangle, ``sim/wind_triangle.py``) or the airspeed
    sent as it is (``"air"``)."""

    def __init__(self, mission: Mission | str, num_envs: int = 1, seed: int | None = None,
                 with_force: bool = False, fidelity: str = "real", nominal: bool = False,
                 profile: str = "ardupilot", shield: bool = True, lead: float | None = None,
                 speed: str = "ground"):
        if num_envs < 1:
            raise ValueError(f"num_envs must be ≥ 1, got {num_envs}")
        if fidelity not in FIDELITIES:
            raise ValueError(f"fidelity must be one of {', '.join(FIDELITIES)}, got {fidelity!r}")
        if profile not in PROFILES:
            raise ValueError(f"profile must be one of {', '.join(PROFILES)}, got {profile!r}")
        if speed not in SPEEDS:
            raise ValueError(f"speed must be one of {', '.join(SPEEDS)}, got {speed!r}")
        self.mission = load_mission(mission) if isinstance(mission, str) else mission
        self.packed: Packed = pack(self.mission, with_force, shield)
        self.with_force, self.shield = with_force, shield
        self.num_envs = num_envs
        self.seed = int(self.mission.seed if seed is None else seed)
        if not 0 <= self.seed < 2**64:
            raise ValueError(f"seed must be in [0, 2**64), got {self.seed}")
        pk = self.packed
        self.num_uavs, self.num_targets, self.num_obstacles = pk.n_uavs, pk.n_targets, pk.n_obstacles
        self.obs_dim, self.action_dim = OBS_DIM, ACTION_DIM
        self.state_dim = 5 * pk.n_uavs + 4 * pk.n_targets + 4 * pk.n_obstacles + 1
        self._st, self._sc, self._bufs = alloc(num_envs, pk.n_uavs, pk.n_targets,
                                                       pk.n_obstacles)
        fidelity = effective_fidelity(self.mission, fidelity)
        self.fidelity, self.nominal, self.profile, self.speed = fidelity, nominal, profile, speed
        self._real = alloc_real(self.mission, num_envs, pk.n_uavs, fidelity == "real", profile,
                                nominal, speed=speed)
        self.lead = world_lead(self.mission, fidelity, nominal, lead, profile)
        self._lead = (float(pk.P[P_L]), float(pk.P[P_UAV_VMAX]), *self.lead)
        self._cur = 0
        big = num_envs >= kernels.PARALLEL_MIN_ENVS
        self._reset_k = kernels.reset_parallel if big else kernels.reset_serial
        self._step_k = kernels.step_parallel if big else kernels.step_serial
        self._args = (np.uint64(self.seed), pk.P, pk.uav_lim, pk.tgt_lim, pk.route,
                      pk.fixed_obstacles, self._st, self._sc, self._real)
        self.reset()

    def _vel(self) -> np.ndarray | None:
        """The sensed ground velocity [E, N, ≥2] the lead follows (the shield's ``kin``)."""
        return self._real.kin if self.fidelity == "real" else None

    def _next(self) -> Out:
        self._cur ^= 1
        return self._bufs[self._cur]

    def reset(self, mask: np.ndarray | None = None) -> np.ndarray:
        """Start new episodes in the envs where ``mask`` [E] is true (all if None)."""
        mask = np.ones(self.num_envs, bool) if mask is None else np.ascontiguousarray(mask, bool)
        if mask.shape != (self.num_envs,):
            raise ValueError(f"mask must have shape ({self.num_envs},), got {mask.shape}")
        prev, out = self._bufs[self._cur], self._next()
        np.copyto(out.obs, prev.obs)
        np.copyto(out.force, prev.force)
        self._reset_k(mask, *self._args, out)
        if self.lead != (0.0, 0.0):
            lead_observation(out.obs, *self._lead, rows=mask, vel=self._vel())
        return out.obs

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict]:
        # C-contiguous float32, as the kernels were compiled for: a strided view (a torch
        # slice's .numpy()) would compile a new specialization, minutes at first use
        a = np.ascontiguousarray(actions, dtype=np.float32)
        if a.shape != (self.num_envs, self.num_uavs, ACTION_DIM):
            raise ValueError(f"actions must have shape {(self.num_envs, self.num_uavs, ACTION_DIM)}"
                             f", got {a.shape}")
        if not np.isfinite(a).all():
            raise ValueError("actions contain NaN or infinity")
        o = self._next()
        self._step_k(a, *self._args, o)
        if self.lead != (0.0, 0.0):
            lead_observation(o.obs, *self._lead, vel=self._vel())
            if o.done.any():  # its ground velocity went with the reset: along the heading
                lead_observation(o.final_obs, *self._lead, rows=o.done)
        info = {"success": o.success, "collision": o.collision, "out_of_bounds": o.outside,
                "truncated": o.truncated, "steps": o.ep_len, "force": o.force,
                "final_obs": o.final_obs, "final_force": o.final_force,
                "shield_active": o.shield_active, "shield_dpsi": o.shield_dpsi,
                "shield_dv": o.shield_dv}
        return o.obs, o.reward, o.done, info

    # -- views of the current state (read-only by convention) ----------------------------
    @property
    def obs(self) -> np.ndarray:
        return self._bufs[self._cur].obs

    @property
    def force(self) -> np.ndarray:
        """Potential-field force [E, N, 2] of the current state (what ``obs`` describes)."""
        return self._bufs[self._cur].force

    @property
    def uav(self) -> np.ndarray:
        """[E, N, STATE_DIM] UAV states (``sim/vehicle.py`` layout)."""
        return self._st.uav

    @property
    def sensed(self) -> np.ndarray:
        """[E, N, STATE_DIM] what each UAV's observation is built from: the sensed states
        under ``fidelity="real"`` (``sim/env_vehicle.py``), else the true ones."""
        return self._real.sensed if self.fidelity == "real" else self._st.uav

    @property
    def realism(self) -> np.ndarray:
        """[E, Q_DIM] each env's realism row of this episode (``sim/realism_params.py``;
        ``fidelity="real"`` only)."""
        return self._real.Q

    @property
    def tgt(self) -> np.ndarray:
        return self._st.tgt

    @property
    def obst(self) -> np.ndarray:
        return self._st.obst

    @property
    def obst_ok(self) -> np.ndarray:
        return self._st.obst_ok

    @property
    def steps(self) -> np.ndarray:
        return self._st.steps

    @property
    def hold(self) -> np.ndarray:
        return self._st.hold

    def state(self) -> np.ndarray:
        """Global state [E, state_dim] for centralized critics: per UAV x, y, cos ψ, sin ψ,
        v (lengths / L, speeds / uav max_speed); per target x, y, vx, vy; per obstacle
        x, y, radius, present; the formation's hold progress."""
        P = self.packed.P
        L, vmax, c = P[P_L], P[P_UAV_VMAX], np.array([P[P_CX], P[P_CY]])
        u, t, E = self._st.uav, self._st.tgt, self.num_envs
        parts = [
            np.concatenate([(u[..., [S_X, S_Y]] - c) / L, np.cos(u[..., S_PSI:S_PSI + 1]),
                            np.sin(u[..., S_PSI:S_PSI + 1]), u[..., S_V:S_V + 1] / vmax],
                           -1).reshape(E, -1),
            np.concatenate([(t[..., [S_X, S_Y]] - c) / L,
                            np.cos(t[..., S_PSI:S_PSI + 1]) * t[..., S_V:S_V + 1] / vmax,
                            np.sin(t[..., S_PSI:S_PSI + 1]) * t[..., S_V:S_V + 1] / vmax],
                           -1).reshape(E, -1),
            np.concatenate([(self.obst[..., :2] - c) / L, self.obst[..., 2:] / L,
                            self.obst_ok[..., None]], -1).reshape(E, -1),
            np.minimum(self._st.hold / P[P_HOLD], 1.0)[:, None],
        ]
        return np.concatenate(parts, axis=1).astype(np.float32)
