"""The realistic vehicle of one world, batched over its vehicles: wind → guidance →
airframe → sensors, one physics step per call (the SITL's tick loop drives it).

:func:`fleet_step` is the compiled step; every piece it calls is an inlined per-vehicle
function, so a batched env can call the same pieces inside its own kernels. A world's
parameters are drawn once per episode (:meth:`RealisticFleet.reset`) from the mission's
ranges; each vehicle has its own row, so a parameter can later differ per vehicle.
"""

from __future__ import annotations

import numpy as np

from uavbridge.mission import Mission
from uavbridge.sim.airframe import (
    AF_DIM, airframe_advance, airframe_gains, airframe_reset, airframe_step, ground_track,
)
from uavbridge.sim.guidance import LAW_HOLD_HEADING, bank_cap, guide_capped
from uavbridge.sim.jit import jit
from uavbridge.sim.rng import episode_key
from uavbridge.sim.noise import STREAM_PARAMS, STREAM_SENSORS, STREAM_WIND, stream_key
from uavbridge.sim.realism_params import (
    Q_DIM,
    Q_WIND_E,
    Q_WIND_N,
    derive_row,
    draw_row,
    max_lag_ticks,
    pack_ranges,
)
from uavbridge.sim.sensors import new_sensor_state, sense_batch, sense_reset_batch
from uavbridge.sim.vehicle import S_ALT, S_PSI, S_V, S_X, S_Y
from uavbridge.sim.wind import WS_DIM, WS_E, WS_N, wind_reset_one, wind_step_one


@jit(inline="always")
def world_draw(world_key, lo, hi, q):
    """The world's realism row ``q`` for the episode key ``world_key``
    (``rng.episode_key``); returns the world's parameter key (the vehicles' streams
    derive from it)."""
    wkey = stream_key(world_key, 0, STREAM_PARAMS)
    draw_row(wkey, lo, hi, q)
    return wkey


@jit(inline="always")
def vehicle_reset(s, x, y, alt, psi, v, q, ws, wind_key):
    """Vehicle row ``s`` in level flight at heading ``psi``, airspeed ``v``, in the wind it
    feels: its gust state ``ws`` starts stationary (``wind_key``: its wind stream)."""
    airframe_reset(s, x, y, alt, psi, v, q[Q_WIND_E], q[Q_WIND_N])
    wind_reset_one(ws, q, wind_key)
    airframe_reset(s, x, y, alt, psi, v, ws[WS_E], ws[WS_N])  # the wind actually felt


@jit(inline="always")
def vehicle_guide(s, course_cmd, speed_cmd, alt_cmd, law, accel, q):
    """One vehicle's guidance demands (bank, airspeed, altitude) toward its setpoint."""
    return vehicle_guide_capped(s, course_cmd, speed_cmd, alt_cmd, law, q,
                                bank_cap(q, law, accel))


@jit(inline="always")
def vehicle_guide_capped(s, course_cmd, speed_cmd, alt_cmd, law, q, bmax):
    """:func:`vehicle_guide` with its ``guidance.bank_cap`` given."""
    course, vg = ground_track(s)
    if law == LAW_HOLD_HEADING:
        course = s[S_PSI]
    return guide_capped(course_cmd, speed_cmd, alt_cmd, course, vg, q, law, bmax)


@jit(inline="always")
def vehicle_constants(q, law, accel):
    """What :func:`vehicle_fly_with` needs of a row and law that stays fixed over many
    steps: ``(bank cap, airframe gains)``."""
    return bank_cap(q, law, accel), airframe_gains(q)


@jit(inline="always")
def vehicle_fly(s, course_cmd, speed_cmd, alt_cmd, law, accel, q, ws):
    """One physics step of one vehicle: guidance, then the kinematic airframe in the wind
    ``ws`` it feels."""
    vehicle_fly_with(s, course_cmd, speed_cmd, alt_cmd, law, q, ws[WS_E], ws[WS_N],
                     vehicle_constants(q, law, accel))


@jit(inline="always")
def vehicle_fly_with(s, course_cmd, speed_cmd, alt_cmd, law, q, wind_e, wind_n, consts):
    """:func:`vehicle_fly` in the wind (u/s) ``wind_e``, ``wind_n``, with the row's
    :func:`vehicle_constants` given."""
    bmax, gains = consts
    b, v, a = vehicle_guide_capped(s, course_cmd, speed_cmd, alt_cmd, law, q, bmax)
    airframe_advance(s, b, v, a, wind_e, wind_n, q, gains)


@jit
def fleet_reset(world_key, lo, hi, Q, init, st, WS, keys, hist, sensed):
    """Draw the world's row, put every vehicle in level flight at ``init[i]`` (vehicle.py
    layout: x, y, alt, ψ, v) and start its gusts and sensors. ``world_key``: the episode's
    key (``rng.episode_key``, as the env's world draw), so env and SITL draw the same
    realism for the same episode."""
    wkey = world_draw(world_key, lo, hi, Q[0])
    for i in range(Q.shape[0]):
        Q[i, :] = Q[0, :]
        keys[i, 0] = stream_key(wkey, i, STREAM_WIND)
        keys[i, 1] = stream_key(wkey, i, STREAM_SENSORS)
        vehicle_reset(st[i], init[i, S_X], init[i, S_Y], init[i, S_ALT], init[i, S_PSI],
                      init[i, S_V], Q[i], WS[i], keys[i, 0])
    sense_reset_batch(hist, sensed, st)


@jit
def fleet_guide(st, setpoints, law, accel, mask, Q, WS, keys, demands, tick):
    """Wind and guidance of the vehicles in ``mask``: their gusts advance one physics step
    and ``demands[N, 3]`` gets (bank rad, airspeed u/s, altitude m) toward ``setpoints[N, 3]``
    (course rad, airspeed u/s, altitude m) by guidance law ``law[N]`` (``guidance.LAW_*``;
    a hold's acceleration limit ``accel[N]``, u/s²). Any airframe then flies the demands."""
    for i in range(st.shape[0]):
        if not mask[i]:
            continue
        wind_step_one(WS[i], Q[i], st[i, S_V], keys[i, 0], tick)
        b, v, a = vehicle_guide(st[i], setpoints[i, 0], setpoints[i, 1], setpoints[i, 2],
                                law[i], accel[i], Q[i])
        demands[i, 0], demands[i, 1], demands[i, 2] = b, v, a


@jit
def fleet_step(st, setpoints, law, accel, mask, Q, WS, keys, hist, sensed, demands, tick):
    """One physics step of the kinematic airframe (:func:`fleet_guide`, then
    ``airframe.airframe_step``) for the vehicles in ``mask``; every vehicle's sensors
    update. ``tick`` ≥ 1."""
    fleet_guide(st, setpoints, law, accel, mask, Q, WS, keys, demands, tick)
    for i in range(st.shape[0]):
        if mask[i]:
            airframe_step(st[i], demands[i, 0], demands[i, 1], demands[i, 2], WS[i, WS_E],
                          WS[i, WS_N], Q[i])
    sense_batch(hist, sensed, st, Q, keys[:, 1], tick)


class RealisticFleet:
    """Arrays of ``n`` realistic vehicles of one mission world.

    ``state`` (true, ``AF_DIM`` columns), ``sensed`` (what telemetry reports), ``Q`` (one
    parameter row per vehicle), ``wind`` (``WS_DIM``: the wind each vehicle feels),
    ``demands`` (the last guidance output: bank, airspeed, altitude).
    """

    def __init__(self, mission: Mission, n: int, profile: str = "ardupilot",
                 physics_hz: float = 50.0, seed: int | None = None,
                 max_lag_s: float | None = None, nominal: bool = False) -> None:
        if not 50.0 <= physics_hz <= 1000.0:
            raise ValueError(f"physics rate must lie in 50…1000 Hz, got {physics_hz:g}")
        self.mission, self.n = mission, n
        self.seed = mission.seed if seed is None else seed
        self.lo, self.hi = pack_ranges(mission, profile, physics_hz, nominal)
        self.h = 1.0 / physics_hz
        self.Q = np.zeros((n, Q_DIM))
        self.state = np.zeros((n, AF_DIM))
        self.wind = np.zeros((n, WS_DIM))
        self.keys = np.zeros((n, 2), np.uint64)
        # the ring buffer covers the mission's largest latency, or ``max_lag_s`` (a SITL
        # whose latency can be raised at run time)
        lag = max_lag_ticks(self.hi) if max_lag_s is None else int(round(max_lag_s * physics_hz))
        self.hist, self.sensed = new_sensor_state(n, max(lag, max_lag_ticks(self.hi)))
        self.demands = np.zeros((n, 3))
        self.mask = np.ones(n, np.bool_)
        self.law = np.zeros(n, np.int64)       # guidance.LAW_* per vehicle (default: track)
        self.accel = np.full(n, np.inf)        # a hold's acceleration limit, u/s²
        self.tick = 0

    def reset(self, init: np.ndarray, env: int = 0, episode: int = 0) -> None:
        """New episode (env ``env``'s ``episode``-th, as ``rng.episode_key`` numbers them):
        draw its parameters; start level at ``init[n, ≥5]`` (vehicle.py layout)."""
        key = np.uint64(episode_key(np.uint64(self.seed), np.uint64(env), np.uint64(episode)))
        fleet_reset(key, self.lo, self.hi, self.Q,
                    np.ascontiguousarray(init, np.float64), self.state, self.wind, self.keys,
                    self.hist, self.sensed)
        self.tick = 0

    def step(self, setpoints: np.ndarray) -> None:
        """One physics step toward ``setpoints[n, 3]`` by ``law`` / ``accel`` (set them first)."""
        self.tick += 1
        fleet_step(self.state, setpoints, self.law, self.accel, self.mask, self.Q, self.wind,
                   self.keys, self.hist, self.sensed, self.demands, self.tick)

    def set_param(self, index: int, value: float, vehicle: int | None = None) -> None:
        """Change one parameter column (all vehicles, or one) and re-derive its row."""
        rows = range(self.n) if vehicle is None else (vehicle,)
        for i in rows:
            self.Q[i, index] = value
            derive_row(self.Q[i])
