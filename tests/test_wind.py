"""Dryden gusts: intensity, correlation time, reproducibility; the wind block's draws."""

import math

import numpy as np
import pytest
from uavbridge.sim.realism_params import (
    Q_DIM,
    Q_GUST_LU,
    Q_GUST_LV,
    Q_GUST_SIG,
    Q_H,
    Q_WIND_DIR,
    Q_WIND_SPD,
    draw_row,
    dryden_scales,
    pack_ranges,
)
from uavbridge.sim.wind import WS_DIM, WS_E, WS_N, wind_reset_batch, wind_step_batch

from uavbridge.mission import MISSIONS_DIR, parse_mission

TEXT = (MISSIONS_DIR / "s4.yaml").read_text()


def mission(wind: str):
    return parse_mission(TEXT.replace("  altitude: 60.0", f"  altitude: 60.0\n  wind: {wind}"))


def gusts(m, n, seconds, v_ms=15.0, seed=3, hz=50.0):
    lo, hi = pack_ranges(m, "ardupilot", hz)
    Q = np.zeros((n, Q_DIM))
    draw_row(np.uint64(seed), lo, hi, Q[0])
    Q[:] = Q[0]
    keys = np.arange(n, dtype=np.uint64) * np.uint64(7919) + np.uint64(seed)
    WS = np.zeros((n, WS_DIM))
    wind_reset_batch(WS, Q, keys)
    v = np.full(n, v_ms / m.world.metres_per_unit)
    out = np.empty((int(seconds * hz), n, 2))
    for k in range(out.shape[0]):
        wind_step_batch(WS, Q, v, keys, k + 1)
        out[k] = WS[:, [WS_E, WS_N]]
    return Q[0], out * m.world.metres_per_unit


def test_gust_std_matches_the_intensity():
    m = mission("{speed: 4, direction_deg: 270, gusts: 2.0}")
    q, g = gusts(m, 64, 60.0)
    e, n = g[..., 0] - 4.0, g[..., 1]  # from the west: longitudinal = east
    # 64 vehicles × 60 s, correlation time L/V ≈ 15 s: the ensemble std is within ~5 %
    assert e.std() == pytest.approx(2.0, rel=0.08)
    assert n.std() == pytest.approx(2.0, rel=0.08)
    assert abs(e.mean()) < 0.3 and abs(n.mean()) < 0.3


def test_gusts_are_correlated_over_the_scale_length():
    m = mission("{speed: 0, direction_deg: 0, gusts: 1.5}")
    q, g = gusts(m, 64, 40.0)
    lu = q[Q_GUST_LU] * m.world.metres_per_unit
    lag = int(round(lu / 15.0 * 50.0))  # one correlation time of the longitudinal filter
    x = g[:, :, 1]  # from the north: longitudinal is north
    r = np.mean(x[:-lag] * x[lag:]) / np.mean(x * x)
    assert r == pytest.approx(math.exp(-1), abs=0.12)
    # one step apart the gusts barely change: no white noise leaks through
    assert np.abs(np.diff(g, axis=0)).max() < 0.5


def test_gusts_replay_from_the_seed():
    m = mission("{gusts: 1.0}")
    a = gusts(m, 3, 5.0, seed=11)[1]
    b = gusts(m, 3, 5.0, seed=11)[1]
    c = gusts(m, 3, 5.0, seed=12)[1]
    assert np.array_equal(a, b)
    assert not np.allclose(a, c)
    assert not np.allclose(a[:, 0], a[:, 1])  # each vehicle flies its own turbulence


def test_calm_air_is_calm():
    q, g = gusts(mission("{speed: 0, gusts: 0}"), 2, 2.0)
    assert np.all(g == 0.0)


def test_scale_lengths_follow_mil_hdbk_1797():
    lu, lv = dryden_scales(60.0)
    h = 60.0 / 0.3048
    assert lu == pytest.approx(h / (0.177 + 0.000823 * h) ** 1.2 * 0.3048)
    assert lv == pytest.approx(lu / 2)
    assert dryden_scales(0.0) == dryden_scales(3.048)  # 10 ft floor


def test_draws_stay_in_the_ranges_and_vary_by_seed():
    m = mission("{speed: [2, 7], direction_deg: [90, 180], gusts: [0.5, 1.5]}")
    lo, hi = pack_ranges(m)
    mpu = m.world.metres_per_unit
    rows = np.zeros((200, Q_DIM))
    for k in range(200):
        draw_row(np.uint64(k), lo, hi, rows[k])
    spd, sig = rows[:, Q_WIND_SPD] * mpu, rows[:, Q_GUST_SIG] * mpu
    d = np.degrees(rows[:, Q_WIND_DIR])
    assert spd.min() >= 2 and spd.max() <= 7 and spd.std() > 1
    assert d.min() >= 90 and d.max() <= 180
    assert sig.min() >= 0.5 and sig.max() <= 1.5
    assert np.all(rows[:, Q_H] == 1 / 50) and np.all(rows[:, Q_GUST_LV] > 0)
