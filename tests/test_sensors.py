"""Sensors: GPS latency, rate and noise; telemetry's source is the sensed row."""

import math

import numpy as np
import pytest
from uavbridge.sim.airframe import A_PHI, A_VGX
from uavbridge.sim.fleet import RealisticFleet
from uavbridge.sim.realism_params import Q_GPS_EVERY, Q_GPS_LAG, Q_GPS_LAG_TICKS
from uavbridge.sim.vehicle import S_ALT, S_PSI, S_V, S_X, S_Y, STATE_DIM

from calm import calm_mission


def fleet(sensors: str, n=2):
    m = calm_mission(sensors=sensors)
    f = RealisticFleet(m, n)
    init = np.zeros((n, STATE_DIM))
    init[:, S_ALT], init[:, S_V], init[:, S_Y] = 60.0, 15.0 / 250.0, np.arange(n) * 0.2
    f.reset(init)
    return f, m


def circle(f, seconds):
    """Fly a steady turn; → (true trace, sensed trace) per physics step."""
    sp = np.tile([math.pi, 15.0 / 250.0, 60.0], (f.n, 1))
    true, sensed = [], []
    for _ in range(int(seconds / f.h)):
        sp[:, 0] = f.state[:, S_PSI] + 1.0  # keep turning left
        f.step(sp)
        true.append(f.state.copy())
        sensed.append(f.sensed.copy())
    return np.array(true), np.array(sensed)


@pytest.mark.parametrize("lag_ms", [100, 160, 200])
def test_gps_position_is_the_true_position_lag_ago(lag_ms):
    f, _ = fleet(f"{{gps_rate_hz: 10, gps_lag_ms: {lag_ms}}}")
    lag = int(round(lag_ms / 1000 / f.h))
    assert f.Q[0, Q_GPS_LAG_TICKS] == lag and f.Q[0, Q_GPS_EVERY] == 5
    true, sensed = circle(f, 6.0)
    k = np.arange(lag + 10, len(true))
    fix = (k + 1) % 5 == 0  # vehicle 0's fixes (tick = k + 1)
    for i in np.nonzero(fix)[0]:
        t = k[i]
        assert np.array_equal(sensed[t, 0, [S_X, S_Y, A_VGX]], true[t - lag, 0, [S_X, S_Y, A_VGX]])
    # between fixes the position is held; the fast sensors are current
    held = k[~fix]
    assert np.array_equal(sensed[held, 0, S_X], sensed[held - 1, 0, S_X])
    assert np.array_equal(sensed[k, 0, S_PSI], true[k, 0, S_PSI])
    assert np.array_equal(sensed[k, 0, A_PHI], true[k, 0, A_PHI])
    moved = np.abs(sensed[k, 0, S_X] - true[k, 0, S_X]).max() * 250
    assert moved > 1.0  # at 15 m/s a 0.1 s lag is 1.5 m behind


def test_fixes_arrive_at_the_gps_rate():
    f, _ = fleet("{gps_rate_hz: 5, gps_lag_ms: 100}")
    true, sensed = circle(f, 4.0)
    changes = np.count_nonzero(np.diff(sensed[:, 0, S_X]) != 0)
    assert changes == pytest.approx(4.0 * 5, abs=1)
    # the second vehicle's fixes come on other ticks: no burst
    a = np.nonzero(np.diff(sensed[:, 0, S_X]))[0] % 10
    b = np.nonzero(np.diff(sensed[:, 1, S_X]))[0] % 10
    assert set(a).isdisjoint(set(b))


def test_noise_has_the_configured_size_and_replays():
    cfg = "{gps_rate_hz: 10, gps_lag_ms: 0, gps_noise_m: 2.0, heading_noise_deg: 3.0}"
    f, _ = fleet(cfg, n=8)
    true, sensed = circle(f, 20.0)
    fix = np.nonzero(np.diff(sensed[:, 0, S_X]))[0] + 1
    err = (sensed[fix, :, S_X] - true[fix, :, S_X]) * 250
    assert err.std() == pytest.approx(2.0, rel=0.15)
    hdg = np.angle(np.exp(1j * (sensed[:, :, S_PSI] - true[:, :, S_PSI])))
    assert np.degrees(hdg.std()) == pytest.approx(3.0, rel=0.1)
    g, _ = fleet(cfg, n=8)
    assert np.array_equal(circle(g, 20.0)[1], sensed)


def test_lag_range_is_drawn_per_episode():
    f, m = fleet("{gps_lag_ms: [100, 250]}")
    lags = set()
    init = f.state[:, :STATE_DIM].copy()
    for ep in range(20):
        f.reset(init, episode=ep)
        assert 0.1 <= f.Q[0, Q_GPS_LAG] <= 0.25
        assert f.hist.shape[1] > f.Q[0, Q_GPS_LAG_TICKS]
        lags.add(f.Q[0, Q_GPS_LAG])
    assert len(lags) == 20
