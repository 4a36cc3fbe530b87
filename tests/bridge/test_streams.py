"""The bridge asks each vehicle for the streams the policy reads (bridge/streams.py)."""

from __future__ import annotations

from bridge_helpers import fly
from pymavlink.dialects.v20 import ardupilotmega as mav

VFR_HUD, POS = mav.MAVLINK_MSG_ID_VFR_HUD, mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT


def test_slow_streams_are_raised_and_fast_ones_left_alone(sitl_env):
    sitl, connect, _ = sitl_env(start="air")
    assert sitl.sched.interval_us(0, VFR_HUD) == 500_000  # the SITL's unasked 2 Hz
    calls = []
    set_us = sitl.sched.set_interval_us
    sitl.sched.set_interval_us = lambda i, m, us, t: calls.append((i, m)) or set_us(i, m, us, t)
    r = fly(connect, max_steps=3)
    assert r["steps"] >= 1
    for i in range(3):
        assert sitl.sched.interval_us(i, VFR_HUD) == 100_000  # asked at 10 Hz
        assert sitl.sched.interval_us(i, POS) == 100_000
    assert {m for _, m in calls} == {VFR_HUD}  # positions and attitude already at 10 Hz: kept
    assert not any("not set" in n for n in r["notes"])


def test_a_vehicle_refusing_a_rate_is_a_note_and_the_flight_goes_on(sitl_env):
    sitl, connect, _ = sitl_env(start="air")
    set_us = sitl.sched.set_interval_us
    sitl.sched.set_interval_us = lambda i, m, us, t: False if i == 1 else set_us(i, m, us, t)
    r = fly(connect, max_steps=3)
    assert r["steps"] >= 1 and r["outcome"] != "lost"
    assert sitl.sched.interval_us(1, VFR_HUD) == 500_000
    notes = [n for n in r["notes"] if "not set" in n]
    assert notes == ["vehicle 2: VFR_HUD at 10 Hz not set (MAV_RESULT_DENIED); flying on its own rate"]
