"""Lockstep (MAV_CMD_USER_2) and the env-step guided response: the SITL flies a client's
setpoint as the env's step, and holds its clock at the client's decision instants."""

from __future__ import annotations

import math

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mav

from uavbridge.sim.vehicle import step_one
from uavbridge.sitl import commands, lockstep
from uavbridge.mavlink.modes import Mode
from uavbridge.sitl.options import SitlOptions
from uavbridge.sitl.server import Sitl


def _sitl(**kw) -> Sitl:
    opt = SitlOptions(**{"n": 2, "mission": "s4", "start": "air", "fidelity": "env",
                         "gcs_port": 0, "api_port_base": 0,
                         "local_port_base": 0, "tracker_port": 0, "quiet": True, **kw})
    s = Sitl(opt)
    s.open()
    return s


def _cmd(sitl: Sitl, i: int, command: int, *p) -> int:
    p = list(p) + [0.0] * (7 - len(p))
    m = mav.MAVLink_command_long_message(i + 1, 1, command, 0, *p)
    return commands.handle(sitl.ctx, i, commands.Cmd(m, False, sitl.ctx), None)


def test_guided_heading_speed_flies_the_envs_step():
    sitl = _sitl()
    try:
        assert commands.request_mode(sitl.ctx, 0, Mode.GUIDED) == commands.ACCEPTED
        s0 = sitl.states[0].copy()
        yaw = math.degrees(0.5 * math.pi - (s0[3] + math.radians(20))) % 360
        assert _cmd(sitl, 0, commands.mav.MAV_CMD_GUIDED_CHANGE_HEADING, 0, yaw) == commands.ACCEPTED
        assert _cmd(sitl, 0, commands.mav.MAV_CMD_GUIDED_CHANGE_SPEED, 0, 17.0) == commands.ACCEPTED
        ap, dt = sitl.aps[0], sitl.mission.world.dt
        ticks = round(dt / sitl.dt)
        mid = None
        for k in range(ticks):
            sitl.step()
            if k == ticks // 2:
                mid = sitl.states[0].copy()
        want = s0.copy()
        step_one(want, ap.heading_hold, ap.cruise_mps() / sitl.mpu, ap.alt_target, sitl.lim, dt)
        assert np.allclose(sitl.states[0], want, rtol=0, atol=1e-9), (sitl.states[0], want)
        # half-way it is on the constant-rate turn (not there yet, as the env's turn)
        assert 0.3 < (mid[3] - s0[3]) / (want[3] - s0[3]) < 0.7
        # a held command: the next period is the env's next step with the same setpoint
        for _ in range(ticks):
            sitl.step()
        step_one(want, ap.heading_hold, ap.cruise_mps() / sitl.mpu, ap.alt_target, sitl.lim, dt)
        assert np.allclose(sitl.states[0], want, rtol=0, atol=1e-9)
    finally:
        sitl.close()


def test_direct_response_turns_at_the_full_rate():
    sitl = _sitl(guided_response="direct")
    try:
        commands.request_mode(sitl.ctx, 0, Mode.GUIDED)
        s0 = sitl.states[0].copy()
        yaw = math.degrees(0.5 * math.pi - (s0[3] + math.radians(20))) % 360
        _cmd(sitl, 0, commands.mav.MAV_CMD_GUIDED_CHANGE_HEADING, 0, yaw)
        for _ in range(round(0.24 / sitl.dt)):
            sitl.step()
        assert abs(math.degrees(sitl.states[0, 3] - s0[3]) - 14.4) < 0.01  # 60°/s, full rate
        for _ in range(round(0.16 / sitl.dt)):
            sitl.step()
        assert abs(math.degrees(sitl.states[0, 3] - s0[3]) - 20) < 0.01  # there in 1/3 s
    finally:
        sitl.close()


def test_lockstep_holds_the_clock_at_each_grant(monkeypatch):
    sitl = _sitl()
    try:
        for _ in range(3):
            sitl.step()
        t_ms = sitl.lockstep_grant(0)  # hold now
        assert t_ms == round(sitl.clock.tick * sitl.dt * 1000)
        tick = sitl.clock.tick
        for _ in range(5):
            sitl.step()
        assert sitl.clock.tick == tick  # time stands
        assert sitl.lockstep_grant(t_ms + 500) == t_ms + 500
        for _ in range(40):
            sitl.step()
        assert sitl.clock.tick == tick + 25  # one 0.5 s period, then held again
        monkeypatch.setattr(lockstep, "TIMEOUT_S", 0.0)
        sitl.step()
        sitl.step()
        assert sitl.hold_tick is None and sitl.clock.tick > tick + 25  # no grant: free-running
        sitl.lockstep_grant(0)
        sitl.lockstep_off("client")
        sitl.step()
        assert sitl.hold_tick is None
    finally:
        sitl.close()


def test_lockstep_command_acks_the_hold_time():
    sitl = _sitl()
    try:
        m = mav.MAVLink_command_long_message(1, 1, commands.LOCKSTEP, 0, 0, 0, 0, 0, 0, 0, 0)
        c = commands.Cmd(m, False, sitl.ctx)
        assert commands.handle(sitl.ctx, 0, c, None) == commands.ACCEPTED
        assert c.result_param2 == round(sitl.clock.tick * sitl.dt * 1000)
        assert _cmd(sitl, 0, commands.LOCKSTEP, 1.5) == commands.DENIED
        assert _cmd(sitl, 0, commands.LOCKSTEP, -1) == commands.ACCEPTED and sitl.hold_tick is None
    finally:
        sitl.close()


def test_scenario_reset_recharges_the_battery_and_clears_failsafes():
    # a long `fly --episodes N` flies > 20 min of sim time: the battery (5 Ah at 12 A) must
    # not run low — RTL mid-episode — because earlier episodes used it
    sitl = _sitl()
    try:
        ap = sitl.aps[0]
        ap.consumed_mah = 4500.0
        ap.batt_fs = ap.fence_fs = True
        assert ap.battery_low()
        sitl.reset_episode(3, 10, 7)
        assert ap.consumed_mah == 0.0 and not (ap.batt_fs or ap.fence_fs or ap.gcs_fs)
        assert not ap.battery_low() and ap.mode is Mode.LOITER
    finally:
        sitl.close()


def test_scenario_reset_ack_says_which_vehicle_flies():
    # the bridge's shield predicts the vehicle the SITL flies: result_param2 1 = the env twin
    for fidelity, twin in (("env", 1), ("real", 0)):
        sitl = _sitl(fidelity=fidelity)
        try:
            m = mav.MAVLink_command_long_message(1, 1, commands.SCENARIO_RESET, 0, 2, 5, 7,
                                                 0, 0, 0, 0)
            c = commands.Cmd(m, False, sitl.ctx)
            assert commands.handle(sitl.ctx, 0, c, None) == commands.ACCEPTED
            assert c.result_param2 == twin
        finally:
            sitl.close()
