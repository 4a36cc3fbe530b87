"""How the SITL's vehicles move each tick, by fidelity.

``--fidelity real`` (the default): the realistic vehicle of ``sim/fleet.py`` — the
autopilot's setpoint goes through lateral guidance to a bank demand, the airframe answers
with its roll and airspeed lags, the wind (mean + Dryden gusts) carries it, and the
sensors (GPS rate, latency, noise) give what telemetry reports and what the autopilot
navigates on. ``--fidelity env``: the env's own step (``sim/vehicle.py`` and, for a
client's heading/speed setpoint, ``response.py``) with perfect sensing — the deterministic
twin of ``eval``, for debugging and lockstep parity.

Both keep one wide row per vehicle (``sim/airframe.py``'s ``AF_DIM`` layout: the env's
state, then bank, ground velocity, climb rate); ``states`` and ``sensed`` are views of its
first ``STATE_DIM`` columns (true and sensed; the same array under ``env``).
"""

from __future__ import annotations

import math

import numpy as np

from uavbridge.mission import Mission
from uavbridge.mission_realism import Wind
from uavbridge.sim.airframe import A_PHI, A_VGX, A_VGY, A_VZ, AF_DIM
from uavbridge.sim.fleet import RealisticFleet
from uavbridge.sim.guidance import LAW_HOLD, LAW_HOLD_HEADING, LAW_TRACK
from uavbridge.sim.jit import jit
from uavbridge.sim.realism_params import (
    Q_GUST_SIG, Q_WIND_DIR, Q_WIND_E, Q_WIND_N, Q_WIND_SPD, derive_row, nav_params,
)
from uavbridge.sim.vehicle import G, S_ALT, S_PSI, S_V, S_W, STATE_DIM, step_batch
from uavbridge.sim.wind import WS_E, WS_N
from uavbridge.sitl.link_delay import SetpointDelay
from uavbridge.sitl.options import SitlOptions
from uavbridge.sitl.realism import RealismParams
from uavbridge.sitl.response import make_response

MODELS = ("kinematic", "jsbsim")
MAX_LAG_S = 1.0  # SIM_GPS_LAG_MS can be raised to 1000 at run time


@jit
def env_columns(af, prev_alt, dt, mpu):
    """The columns the env's model does not keep, from its state: the bank of a coordinated
    turn at the step's yaw rate, ground velocity = air velocity (no wind), climb rate."""
    for i in range(af.shape[0]):
        v, psi = af[i, S_V], af[i, S_PSI]
        af[i, A_PHI] = -math.atan2(v * mpu * af[i, S_W], G)  # a right turn banks right
        af[i, A_VGX] = v * math.cos(psi)
        af[i, A_VGY] = v * math.sin(psi)
        af[i, A_VZ] = (af[i, S_ALT] - prev_alt[i]) / dt


def with_wind(m: Mission, speed: float | None, direction: float | None,
              gusts: float | None) -> Mission:
    """The mission with ``--wind / --wind-dir / --gusts`` (m/s, deg "from", m/s) fixed."""
    if speed is None and direction is None and gusts is None:
        return m
    w = (m.world.wind or Wind()).model_dump()
    for k, v in (("speed", speed), ("direction_deg", direction), ("gusts", gusts)):
        if v is not None:
            w[k] = [v, v]
    world = m.world.model_copy(update={"wind": Wind.model_validate(w)})
    return m.model_copy(update={"world": world})


class Physics:
    def __init__(self, opt: SitlOptions, mission: Mission, n: int, lim: np.ndarray,
                 tick_dt: float, seed: int, geo) -> None:
        self.real = opt.fidelity == "real"
        self.model = opt.model
        self.mpu, self.dt, self.lim = mission.world.metres_per_unit, tick_dt, lim
        self.mission = with_wind(mission, opt.wind, opt.wind_dir, opt.gusts)
        self.fleet: RealisticFleet | None = None
        self.jsbsim = None  # --model jsbsim: sitl/model_jsbsim.py
        self.response = None
        self.params: RealismParams | None = None
        self.delay: SetpointDelay | None = None
        self.seed = seed
        if self.real:
            self.fleet = RealisticFleet(self.mission, n, opt.profile, physics_hz=1.0 / tick_dt,
                                        seed=seed, max_lag_s=MAX_LAG_S)
            self.af, self.af_sensed = self.fleet.state, self.fleet.sensed
            self.delay = SetpointDelay(self.fleet.Q, tick_dt)
            self.law, self.accel = self.fleet.law, self.fleet.accel
            if opt.model == "jsbsim":
                from uavbridge.sitl.model_jsbsim import JsbsimModel
                self.jsbsim = JsbsimModel(self.fleet, geo, tick_dt)
            self.params = RealismParams(opt.profile, self.mpu,
                                        nav_params(self.mission, opt.profile))
            self.user: list[dict[str, float]] = [{} for _ in range(n)]
        else:
            self.af = np.zeros((n, AF_DIM))
            self.law, self.accel = np.zeros(n, np.int64), np.zeros(n)  # the twin ignores them
            self.af_sensed = self.af
            self.response = make_response(opt.guided_response, n, lim, mission.world.dt, tick_dt)
        self.states = self.af[:, :STATE_DIM]
        self.sensed = self.af_sensed[:, :STATE_DIM]

    def warm(self, sp: np.ndarray) -> None:
        """Compile (or load) the kernels a tick calls, now rather than on the first tick."""
        step_batch(self.states[:0], sp[:0], self.lim, self.dt)
        env_columns(self.af[:0], np.zeros(0), self.dt, self.mpu)
        if self.response is not None:
            self.response.before(self.states[:0], sp[:0])
            self.response.after(self.states[:0])

    def settle(self, prev_alt: np.ndarray, env: int = 0, episode: int = 0) -> None:
        """After the server placed every vehicle (``states``): start the episode's realism
        (draw its parameters, gusts, sensors) from the env's key for (``env``, ``episode``)."""
        if self.fleet is None:
            env_columns(self.af, prev_alt, self.dt, self.mpu)
            if self.response is not None:
                self.response.reset()
            return
        self.fleet.reset(self.states.copy(), env=env, episode=episode)
        self.delay.reset((self.seed, env, episode), self.states)
        if self.jsbsim is not None:
            self.jsbsim.reset()
        for i, user in enumerate(self.user):  # a value set over MAVLink outlives the episode
            for name, value in user.items():
                self._apply(i, name, value)

    def guided_hold(self, i: int, hold: bool, on_course: bool = True,
                    accel_mps2: float = 0.05) -> None:
        """Vehicle ``i``'s lateral law this tick: a held guided heading (ArduPlane's
        GUIDED_CHANGE_HEADING P controller, bank ≤ atan(accel / g)) or course tracking."""
        self.law[i] = (LAW_TRACK if not hold else LAW_HOLD if on_course else LAW_HOLD_HEADING)
        self.accel[i] = accel_mps2 / self.mpu

    def step(self, sp: np.ndarray, flying: np.ndarray, client: np.ndarray, frozen: bool,
             prev_alt: np.ndarray) -> None:
        """One tick: the vehicles in ``flying`` fly toward ``sp`` (course/heading rad,
        speed u/s, alt m); ``client``: those on a client's heading/speed setpoint."""
        if frozen:
            return
        if self.delay is not None:
            sp = self.delay(sp, client & flying)
        if self.jsbsim is not None:
            self.jsbsim.step(sp, flying)
            return
        if self.fleet is not None:
            self.fleet.mask[:] = flying
            self.fleet.step(sp)
            return
        st, rs = self.states, self.response
        if rs is not None:
            rs.mask[:] = client & flying
            rs.before(st, sp)
        grounded = ~flying
        if grounded.any():
            keep = st[grounded].copy()
            step_batch(st, sp, self.lim, self.dt)
            st[grounded] = keep
        else:
            step_batch(st, sp, self.lim, self.dt)
        if rs is not None:
            rs.after(st)
        env_columns(self.af, prev_alt, self.dt, self.mpu)

    def describe(self) -> dict:
        """Which vehicle flew, for reports: fidelity, airframe and the weather of vehicle 1."""
        if self.fleet is None:
            return {"fidelity": "env", "model": "env step", "weather": "calm (env twin)"}
        q = self.fleet.Q[0]
        spd, gust = q[Q_WIND_SPD] * self.mpu, q[Q_GUST_SIG] * self.mpu
        weather = "calm air" if spd == 0 and gust == 0 else (
            f"wind {spd:.1f} m/s from {math.degrees(q[Q_WIND_DIR]) % 360:.0f}°, "
            f"gusts {gust:.1f} m/s")
        return {"fidelity": "real", "model": self.model, "weather": weather,
                "wind_mps": round(float(spd), 2), "gusts_mps": round(float(gust), 2)}

    def new_crashes(self) -> list[int]:
        """Vehicles whose airframe crashed (diverged, hit the ground) in the last tick."""
        return self.jsbsim.new_crashes if self.jsbsim is not None else []

    # -- wind and parameters ------------------------------------------------------------
    def estimated_wind_ne(self, i: int) -> tuple[float, float]:
        """The wind vehicle ``i``'s autopilot reports (WIND, WIND_COV), m/s (north, east):
        the mean wind. An autopilot's wind states drift slowly (ArduPilot
        ``EK3_WIND_PNOISE``, PX4 ``EKF2_WIND_NSD``): they settle on the mean, not the gusts.
        The env's ``real_sense`` reports the same."""
        if self.fleet is None:
            return 0.0, 0.0
        q = self.fleet.Q[i]
        return float(q[Q_WIND_N] * self.mpu), float(q[Q_WIND_E] * self.mpu)

    def wind_ne(self, i: int) -> tuple[float, float]:
        """The wind vehicle ``i`` feels now, m/s (north, east: where it blows toward)."""
        if self.fleet is None:
            return 0.0, 0.0
        w = self.fleet.wind[i]
        return float(w[WS_N] * self.mpu), float(w[WS_E] * self.mpu)

    def param_values(self, i: int) -> dict[str, tuple[float, int]]:
        """The realism parameters of vehicle ``i`` as a GCS sees them, name → (value, MAVLink
        type); none under ``env``."""
        if self.params is None:
            return {}
        shown = self.params.shown(self.fleet.Q[i], self.user[i])
        return {k: (v, self.params.type_of(k)) for k, v in shown.items()}

    def set_param(self, i: int, name: str, value: float) -> bool:
        """PARAM_SET of a realism parameter: the simulation of vehicle ``i`` changes now."""
        if self.params is None or name not in self.params.names:
            return False
        self.user[i][name] = value
        self._apply(i, name, value)
        return True

    def _apply(self, i: int, name: str, value: float) -> None:
        q = self.fleet.Q[i]
        self.params.apply(q, name, value, self.params.shown(q, self.user[i]))
        derive_row(q)
