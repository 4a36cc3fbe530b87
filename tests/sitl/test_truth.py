"""The SITL's log of true states (uavbridge/sitl/truth.py) and the bridge's judgment on it
(WorldView.judge): the step's outcome test on the truth, the telemetry's geometry kept for
the observation."""

from __future__ import annotations

import numpy as np

from uavbridge.bridge.worldview import WorldView
from uavbridge.mission import load_mission
from uavbridge.sim.vehicle import S_PSI, S_V, S_X, S_Y, STATE_DIM
from uavbridge.sitl.truth import TruthLog


def test_the_log_holds_the_last_seconds_by_tick():
    log = TruthLog(2, 1, 0.02, seconds=1.0)
    for tick in range(120):
        log.record(tick, np.full((2, STATE_DIM), float(tick)), np.full((1, STATE_DIM), -tick))
    uav, tgt = log.at(119 * 0.02)
    assert uav[0, 0] == 119.0 and tgt[0, 0] == -119.0
    assert log.at(100 * 0.02 + 0.004)[0][1, 3] == 100.0  # the nearest tick
    assert log.at(10 * 0.02) is None  # overwritten
    assert log.at(130 * 0.02) is None  # not flown yet


def _view() -> WorldView:
    m = load_mission("s3")
    v = WorldView(m)
    v.uav_ok[:] = True
    v.tgt_ok[:] = True
    v.uav[:, S_X] = np.linspace(-0.5, 0.5, v.N)
    v.uav[:, S_PSI], v.uav[:, S_V] = 0.5, 0.05
    v.tgt[:, S_X], v.tgt[:, S_Y] = 0.3, 0.3
    return v


def test_judging_on_the_truth_is_the_check_of_the_true_world_and_keeps_the_telemetrys():
    v = _view()
    sensed = v.uav.copy()
    truth_u, truth_t = sensed.copy(), v.tgt.copy()
    truth_u[0, S_X], truth_u[0, S_Y] = truth_u[1, S_X], truth_u[1, S_Y] + 0.01  # a collision
    v.geometry()
    seen = v.judge()
    assert not seen[1]  # the telemetry's world has none
    judged = v.judge((truth_u, truth_t))
    assert judged[1] and judged[3] < seen[3]
    assert np.array_equal(v.uav, sensed)  # the telemetry's world is back, with its geometry
    assert v.judge() == seen
    w = _view()
    w.uav[:] = truth_u
    w.geometry()
    assert w.judge() == judged  # the same as judging that world as telemetry
