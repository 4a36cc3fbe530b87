"""The env's realistic vehicle (``sim/env_vehicle.py``): the SITL's per-episode draw, the
sub-step rate, ``nominal``, the sensed observation, the wind — the vehicle itself, so the
safety shield (tests/test_shield.py) is off."""

import math

import numpy as np
import pytest
from calm import calm_mission
from uavbridge.sim.airframe import AF_DIM
from uavbridge.sim.env import UavEnv
from uavbridge.sim.env_vehicle import SUBSTEPS
from uavbridge.sim.fleet import RealisticFleet, vehicle_fly, vehicle_reset
from uavbridge.sim.guidance import LAW_HOLD, LAW_TRACK
from uavbridge.sim.realism_params import (
    Q_GPS_EVERY,
    Q_GPS_LAG_TICKS,
    Q_GUST_SIG,
    Q_H,
    Q_ROLL_TAU,
    Q_WIND_DIR,
    Q_WIND_SPD,
    derive_row,
    lateral_accel_limit,
    pack_ranges,
)
from uavbridge.sim.vehicle import S_PSI, S_V, S_X, S_Y, wrap_angle


def _wrap(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi
from uavbridge.sim.wind import WS_DIM

from uavbridge.mission import load_mission

M = load_mission("s4")
MPU = M.world.metres_per_unit
RATE_COLUMNS = (Q_H, Q_GPS_EVERY, Q_GPS_LAG_TICKS)  # follow the physics rate, not the draw


def test_the_env_draws_the_sitls_realism_for_each_episode():
    env = UavEnv(M, num_envs=3, seed=21, shield=False)
    fleet = RealisticFleet(M, M.uav.count, seed=21)
    keep = np.ones(env.realism.shape[1], bool)
    keep[list(RATE_COLUMNS)] = False
    for episode in range(3):
        for e in range(3):
            fleet.reset(env.uav[e], env=e, episode=episode)
            assert np.array_equal(env.realism[e, keep], fleet.Q[0, keep]), (episode, e)
        env.reset()
    assert len({round(float(q), 12) for q in env.realism[:, Q_ROLL_TAU]}) == 3  # drawn


def _one_decision(hz, tau, v0, vc, turn, wind, law):
    lo, _ = pack_ranges(M, "ardupilot", hz)
    q = lo.copy()
    q[Q_ROLL_TAU], q[Q_WIND_SPD], q[Q_WIND_DIR], q[Q_GUST_SIG] = tau, wind / MPU, 1.0, 0.0
    derive_row(q)
    s, ws = np.zeros(AF_DIM), np.zeros(WS_DIM)
    vehicle_reset(s, 0.0, 0.0, 60.0, 0.3, v0 / MPU, q, ws, np.uint64(5))
    accel = lateral_accel_limit(M) / MPU if law == LAW_HOLD else math.inf
    for d in range(2):  # the second decision starts banked and turning
        for _ in range(int(round(hz * M.world.dt))):
            vehicle_fly(s, 0.3 + turn * (d + 1), vc / MPU, 60.0, law, accel, q, ws)
    return s


@pytest.mark.parametrize("law", [LAW_HOLD, LAW_TRACK])
def test_substep_rate_matches_the_sitls_50_hz(law):
    """The env's sub-step rate against the SITL's 50 Hz over decisions of the default
    ranges' worst cases (roll τ 0.3 and 0.8 s, 9…20 m/s, turns up to 172°, 7 m/s wind).
    Measured at 20 Hz (10 sub-steps): ≤ 0.06 m, 0.74° (ArduPlane's held course) and
    0.01 m, 0.1° (PX4's course tracking); 16 Hz already reaches 1.0°, 10 Hz 3°."""
    env_hz = SUBSTEPS / M.world.dt
    pos = hdg = spd = 0.0
    for tau in (0.3, 0.8):
        for v0, vc in ((9, 9), (9, 20), (20, 9), (20, 20)):
            for turn in (0.5, 1.5, 3.0):
                for wind in (0.0, 7.0):
                    a = _one_decision(50.0, tau, v0, vc, turn, wind, law)
                    b = _one_decision(env_hz, tau, v0, vc, turn, wind, law)
                    pos = max(pos, math.hypot(a[S_X] - b[S_X], a[S_Y] - b[S_Y]) * MPU)
                    hdg = max(hdg, abs(math.degrees(wrap_angle(a[S_PSI] - b[S_PSI]))))
                    spd = max(spd, abs(a[S_V] - b[S_V]) * MPU)
    assert pos < 0.3 and hdg < 1.0 and spd < 0.05, (pos, hdg, spd)


def _fly(env, steps, action):
    act = np.broadcast_to(np.asarray(action, np.float32),
                          (env.num_envs, env.num_uavs, 2)).copy()
    out = []
    for _ in range(steps):
        _, _, done, _ = env.step(act)
        out.append((env.uav.copy(), env.sensed.copy(), done.copy()))
    return out


def test_nominal_turns_wind_and_sensor_effects_off_but_keeps_the_response():
    env = UavEnv(M, num_envs=4, seed=3, nominal=True, shield=False)
    q = env.realism
    for k in (Q_WIND_SPD, Q_GUST_SIG):
        assert np.all(q[:, k] == 0.0)
    assert np.allclose(q[:, Q_ROLL_TAU], 0.55)  # the middle of the default 0.3…0.8 s
    for uav, sensed, done in _fly(env, 6, [0.0, 1.0]):
        live = ~done
        assert np.allclose(sensed[live][..., [S_X, S_Y, S_PSI, S_V]],
                           uav[live][..., [S_X, S_Y, S_PSI, S_V]], atol=1e-9)
    # the response stays: a commanded 90° turn is not done in one decision
    ideal = UavEnv(M, num_envs=4, seed=3, fidelity="env", shield=False)
    a = _fly(env, 1, [0.0, -1.0])[0][0]
    b = _fly(ideal, 1, [0.0, -1.0])[0][0]
    assert np.abs(_wrap(a[..., S_PSI] - b[..., S_PSI])).max() > math.radians(5)


def test_sensed_position_carries_the_configured_noise():
    quiet = "gps_lag_ms: 0, setpoint_delay_ms: 0, decision_jitter_ms: 0"
    noisy = UavEnv(calm_mission(sensors=f"{{gps_noise_m: 2, {quiet}}}"), 64, seed=4,
                   shield=False)
    clean = UavEnv(calm_mission(sensors=f"{{gps_noise_m: 0, {quiet}}}"), 64, seed=4,
                   shield=False)
    # the same flight (a steady action does not read the obs): the sensed rows differ by
    # the noise alone
    a, b = _fly(noisy, 8, [1.0, 0.0]), _fly(clean, 8, [1.0, 0.0])
    assert all(np.array_equal(x[0], y[0]) for x, y in zip(a, b))
    d = np.concatenate([(x[1] - y[1])[..., [S_X, S_Y]].ravel() for x, y in zip(a, b)]) * MPU
    assert abs(d.mean()) < 0.2 and np.std(d) == pytest.approx(2.0, rel=0.1)


def test_sensed_position_lags_by_the_gps_latency():
    lag = 0.2
    m = calm_mission(sensors=f"{{gps_lag_ms: {lag * 1000:g}, setpoint_delay_ms: 0, "
                     "decision_jitter_ms: 0}")
    env = UavEnv(m, num_envs=32, seed=5, shield=False)
    period = 1.0 / m.sensors.gps_rate_hz
    for uav, sensed, done in _fly(env, 16, [1.0, 0.0])[8:]:  # straight and level by now
        d = (uav - sensed)[~done]
        behind = np.hypot(d[..., S_X], d[..., S_Y]) / uav[~done][..., S_V]
        # the fix is lag old when it arrives and ages until the next one
        assert behind.min() > lag - 0.02 and behind.max() < lag + period + 0.02


def test_wind_carries_the_vehicle_and_it_crabs_into_a_crosswind():
    tail = UavEnv(calm_mission(wind="{speed: 5, direction_deg: 270, gusts: 0}"), 8, seed=6,
                  shield=False)
    cross = UavEnv(calm_mission(wind="{speed: 5, direction_deg: 0, gusts: 0}"), 8, seed=6,
                   shield=False)
    east = [1.0, 0.0]  # the course: east, at full speed
    uav, sensed, done = _fly(tail, 20, east)[-1]
    gain = (sensed[..., S_V] - uav[..., S_V])[~done] * MPU  # groundspeed − airspeed
    assert gain == pytest.approx(np.full_like(gain, 5.0), abs=0.3)
    uav, sensed, done = _fly(cross, 20, east)[-1]
    nose = uav[~done][..., S_PSI]  # wind from the north: the nose turns into it
    assert np.all(nose > math.radians(10))
    assert np.abs(_wrap(nose)).max() < math.radians(30)
