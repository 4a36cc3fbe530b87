"""The policy's speed over the ground (``sim/wind_triangle.py``): the triangle itself, the env
flying it in a steady wind, and the bridge sending the env's setpoint for the same world."""

import math

import numpy as np
import pytest
from calm import calm_mission
from uavbridge.bridge.control_loop import ControlLoop
from uavbridge.bridge.setpoints import SetpointStream
from uavbridge.bridge.worldview import WorldView
from uavbridge.sim.env import UavEnv
from uavbridge.sim.vehicle import S_PSI, S_V, pack_limits
from uavbridge.sim.wind_triangle import airspeed_for, wind_estimate

VMIN, VMAX = 9.0, 20.0


def test_calm_air_sends_the_ground_speed_and_a_wind_adds_or_takes_its_component():
    assert airspeed_for(0.3, 14.0, 0.0, 0.0, VMIN, VMAX) == pytest.approx(14.0)
    assert airspeed_for(0.0, 14.0, -5.0, 0.0, VMIN, VMAX) == pytest.approx(19.0)  # headwind
    assert airspeed_for(0.0, 14.0, 5.0, 0.0, VMIN, VMAX) == pytest.approx(9.0)    # tailwind
    # a crosswind: the air vector crabs, longer than the ground speed
    assert airspeed_for(0.0, 12.0, 0.0, 5.0, VMIN, VMAX) == pytest.approx(13.0)
    # out of reach: downwind slower than airspeed_min + wind, upwind faster than the max
    assert airspeed_for(0.0, 10.0, 5.0, 0.0, VMIN, VMAX) == VMIN
    assert airspeed_for(math.pi, 18.0, 5.0, 0.0, VMIN, VMAX) == VMAX


def test_the_wind_estimate_is_ground_velocity_less_the_air_vector():
    psi, va, we, wn = 0.4, 15.0, -3.0, 2.0
    vx, vy = va * math.cos(psi) + we, va * math.sin(psi) + wn
    assert wind_estimate(vx, vy, va, psi) == pytest.approx((we, wn))


def _headwind_env(speed):
    # wind from the east (90°) at 5 m/s against an eastbound course, no gusts, no noise
    m = calm_mission(wind="{speed: 5, direction_deg: 90, gusts: 0}")
    return m, UavEnv(m, 8, seed=6, shield=False, nominal=False, speed=speed)


@pytest.mark.parametrize("speed", ["ground", "air"])
def test_the_env_flies_the_policys_speed_over_the_ground(speed):
    m, env = _headwind_env(speed)
    mpu = m.world.metres_per_unit
    lo, hi = m.uav.min_speed * mpu, m.uav.max_speed * mpu
    act = np.zeros((env.num_envs, env.num_uavs, 2), np.float32)
    act[..., 0] = 0.5  # east at half the speed range
    want = lo + 0.5 * (hi - lo)
    done_any = np.zeros(env.num_envs, bool)
    for _ in range(12):  # 6 s: the airspeed's response takes seconds
        _, _, done, _ = env.step(act)
        done_any |= done
    ok = ~done_any
    assert ok.any()
    sent = env._sc.cmd[ok][..., 1] * mpu  # the airspeed setpoint
    ground = env.sensed[ok][..., S_V] * mpu  # the GPS fix's ground speed
    if speed == "ground":  # the 5 m/s headwind added to the airspeed sent
        assert sent == pytest.approx(np.full_like(sent, want + 5.0), abs=0.3)
        assert np.all(np.abs(ground - want) < 2.0)  # and closing on it
    else:  # the airspeed sent as it is: the headwind takes its 5 m/s off the ground speed
        assert sent == pytest.approx(np.full_like(sent, want))
        assert ground == pytest.approx(np.full_like(ground, want - 5.0), abs=0.3)


def test_the_bridge_sends_the_envs_setpoint_for_the_same_sensed_world():
    """Decision by decision from the episode's start: fed the env's sensed world, the
    bridge's control loop sends the setpoint the env flies."""
    m, env = _headwind_env("ground")
    rng = np.random.default_rng(1)
    v = WorldView(m)
    lim = pack_limits(m.uav, m.world.metres_per_unit)
    loop = ControlLoop(None, v, m, None, lim, SetpointStream(env.num_uavs, None), None,
                       shield=False, ground_speed=True, rate_hz=10.0, max_steps=10,
                       lost_after_s=2.0, end_on_outcome=True, kill_after_steps=None,
                       log_step=lambda *a: None, progress=None, notes=[])
    changed = False
    for _ in range(8):
        act = rng.uniform(-1, 1, (env.num_envs, env.num_uavs, 2)).astype(np.float32)
        v.uav[:], v.uav_ok[:] = env.sensed[0], True  # what this decision is made on
        v.kin[:] = env._real.kin[0]
        plain = _plain_speeds(act[0], env.sensed[0], lim)
        _, _, done, _ = env.step(act)
        assert not done[0]
        want = env._sc.cmd[0]  # the shield is off: the setpoints as the action gave them
        loop.setpoints(act[0], np.zeros(env.num_uavs))
        # the env's actions are float32 inside its kernel: they agree to its precision
        assert np.allclose(loop.cmd_sp[:, 0], want[:, 0], rtol=0, atol=1e-6)  # rad
        assert np.allclose(loop.cmd_sp[:, 1], want[:, 1], rtol=1e-6, atol=0)  # u/s
        changed |= not np.allclose(want[:, 1], plain)
    assert changed  # the wind changed the speeds sent


def _plain_speeds(act, uav, lim):
    from uavbridge.sim.vehicle import action_to_setpoint
    return np.array([action_to_setpoint(float(a[0]), float(a[1]), u[S_PSI], lim)[1]
                     for a, u in zip(act, uav)])


def test_the_bridge_reads_the_autopilots_wind_and_falls_back_to_its_own_estimate():
    from pymavlink.dialects.v20 import ardupilotmega as mav

    from uavbridge.bridge.fleet import Fleet
    from uavbridge.mavlink.geo import Geo
    from uavbridge.mission import load_mission
    from uavbridge.sim.shield import KN_DIM, KN_WE, KN_WN

    m = load_mission("s4")
    mpu = m.world.metres_per_unit
    f = Fleet(2, 2, Geo.of(m))
    f.vel[:] = (15.0 / mpu, 3.0 / mpu)  # east 15, north 3 m/s over the ground
    f.airspeed[:] = 15.0 / mpu
    f.pos[:, 3] = 0.0                   # the nose east: a 3 m/s wind toward the north
    f.ingest(0, mav.MAVLink_wind_message(270.0, 5.0, 0.0), 0.0)  # ArduPilot: from the west
    kin = np.zeros((2, KN_DIM))
    f.fill_kin(kin, np.zeros((2, 3)))
    assert kin[0, [KN_WE, KN_WN]] * mpu == pytest.approx([5.0, 0.0], abs=1e-9)
    assert kin[1, [KN_WE, KN_WN]] * mpu == pytest.approx([0.0, 3.0], abs=1e-9)  # not heard yet
    f.ingest(1, mav.MAVLink_wind_cov_message(0, -2.0, 1.0, 0, 0, 0, 60.0, 0, 0), 0.0)  # PX4: N, E
    f.fill_kin(kin, np.zeros((2, 3)))
    assert kin[1, [KN_WE, KN_WN]] * mpu == pytest.approx([1.0, -2.0], abs=1e-6)
