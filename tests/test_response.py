"""The realistic vehicle's step responses against ArduPlane's documented behaviour:
bank time constant, turn radius at the bank limit, airspeed step, drift in wind."""

import math

import numpy as np
import pytest
from uavbridge.sim.airframe import A_PHI, A_VGX, A_VGY, AF_DIM, airframe_reset, airframe_step
from uavbridge.sim.fleet import RealisticFleet
from uavbridge.sim.guidance import LAW_HOLD, guide
from uavbridge.sim.realism_params import (
    Q_BANK_MAX,
    Q_DIM,
    Q_G,
    Q_H,
    Q_NAV_K,
    Q_ROLL_RMAX,
    Q_ROLL_TAU,
    Q_V_TAU,
    Q_VMAX,
    Q_VMIN,
    Q_WIND_E,
    Q_WIND_N,
    draw_row,
    pack_ranges,
)
from uavbridge.sim.vehicle import S_ALT, S_PSI, S_V, S_X, S_Y, STATE_DIM, wrap_angle

from calm import calm_mission

from uavbridge.mission import MISSIONS_DIR, parse_mission

M = calm_mission()
MPU = M.world.metres_per_unit
HZ = 50.0


def row(mission=M, profile="ardupilot", hz=HZ):
    lo, hi = pack_ranges(mission, profile, hz)
    q = np.zeros(Q_DIM)
    draw_row(np.uint64(1), lo, hi, q)
    return q


def fly(q, s, seconds, bank=None, v=None, alt=60.0, wind=(0.0, 0.0)):
    """Hold fixed demands (``None``: keep the current value) for ``seconds``; → trace."""
    out = []
    for _ in range(int(round(seconds / q[Q_H]))):
        airframe_step(s, s[A_PHI] if bank is None else bank, s[S_V] if v is None else v, alt,
                      wind[0], wind[1], q)
        out.append(s.copy())
    return np.array(out)


def level(q, v=15.0 / MPU, psi=0.0, wind=(0.0, 0.0)):
    s = np.zeros(AF_DIM)
    airframe_reset(s, 0.0, 0.0, 60.0, psi, v, wind[0], wind[1])
    return s


@pytest.mark.parametrize("tau", [0.3, 0.5, 1.0])
def test_bank_step_reaches_63_percent_at_tau(tau):
    q = row()
    q[Q_ROLL_TAU] = tau
    step = math.radians(30)
    tr = fly(q, level(q), 3 * tau, bank=step)
    t = (np.arange(len(tr)) + 1) * q[Q_H]
    frac = tr[:, A_PHI] / step
    t63 = np.interp(1 - math.exp(-1), frac, t)
    assert abs(t63 - tau) < 0.02 * tau + q[Q_H]
    assert np.all(np.diff(frac) > 0) and frac[-1] < 1.0  # first order: no overshoot


def test_bank_rate_limit_caps_the_roll_rate():
    q = row()
    q[Q_ROLL_RMAX] = math.radians(45)
    tr = fly(q, level(q), 1.0, bank=math.radians(45))
    rate = np.diff(tr[:, A_PHI]) / q[Q_H]
    assert rate.max() <= math.radians(45) + 1e-9
    assert rate.max() > math.radians(44)  # the cap, not the time constant, binds


@pytest.mark.parametrize("v_ms", [10.0, 15.0, 20.0])
def test_steady_turn_radius_at_the_bank_limit(v_ms):
    q = row()
    v = v_ms / MPU
    s = level(q, v)
    q[Q_BANK_MAX] = math.radians(20)  # LIM_ROLL_CD 2000: the L1 demand of a 90° error clips
    b, _, _ = guide(math.pi / 2, v, 60.0, 0.0, v, q)
    assert b == -q[Q_BANK_MAX]
    phi = b
    fly(q, s, 5 * q[Q_ROLL_TAU], bank=phi)  # settle the bank
    tr = fly(q, s, 2 * math.pi * v / (q[Q_G] * math.tan(abs(phi))), bank=phi)
    xy = tr[:, [S_X, S_Y]] * MPU
    # least-squares circle fit
    A = np.c_[2 * xy, np.ones(len(xy))]
    c = np.linalg.lstsq(A, (xy ** 2).sum(1), rcond=None)[0]
    radius = math.sqrt(c[2] + c[0] ** 2 + c[1] ** 2)
    expect = v_ms ** 2 / (9.80665 * math.tan(abs(phi)))
    assert radius == pytest.approx(expect, rel=0.03)
    assert np.all(np.diff(np.unwrap(tr[:, S_PSI])) > 0)  # left bank: counter-clockwise


def test_guidance_bank_follows_l1():
    q = row()
    v = 15.0 / MPU
    for eta_deg in (5.0, 20.0, 60.0, 90.0, 150.0):
        b, _, _ = guide(math.radians(eta_deg), v, 60.0, 0.0, v, q)
        eta = math.radians(min(eta_deg, 90.0))  # |η| is capped at 90°
        l1 = 17.0 * 0.75 * 15.0 / math.pi  # NAVL1_PERIOD · DAMPING · V / π, metres
        a = 2 * 15.0 ** 2 / l1 * math.sin(eta)
        want = -min(math.atan(a / 9.80665), math.radians(M.uav.max_bank_deg))
        assert b == pytest.approx(want, rel=1e-9), eta_deg
    b, _, _ = guide(-math.radians(20), v, 60.0, 0.0, v, q)
    assert b > 0  # a clockwise correction banks right


def test_guidance_clips_airspeed_demand():
    q = row()
    assert guide(0.0, 100.0, 60.0, 0.0, 0.05, q)[1] == q[Q_VMAX]
    assert guide(0.0, 0.0, 60.0, 0.0, 0.05, q)[1] == q[Q_VMIN]


def test_px4_profile_uses_its_own_gains():
    qa, qp = row(), row(profile="px4")
    assert qp[Q_ROLL_TAU] == pytest.approx(0.4) and qa[Q_ROLL_TAU] == pytest.approx(0.5)
    assert qp[Q_NAV_K] == pytest.approx(4 * math.pi * 0.7 / 10)
    assert qa[Q_NAV_K] == pytest.approx(2 * math.pi / (17 * 0.75))


def test_airspeed_step_is_first_order_within_accel_limit():
    q = row()
    q[Q_V_TAU] = 2.0
    v0, v1 = 12.0 / MPU, 14.0 / MPU  # small step: the time constant binds, not max_accel
    tr = fly(q, level(q, v0), 6.0, bank=0.0, v=v1)
    t = (np.arange(len(tr)) + 1) * q[Q_H]
    frac = (tr[:, S_V] - v0) / (v1 - v0)
    assert np.interp(1 - math.exp(-1), frac, t) == pytest.approx(2.0, abs=0.03)
    big = fly(q, level(q, 9.0 / MPU), 1.0, bank=0.0, v=20.0 / MPU)
    acc = np.diff(big[:, S_V]) / q[Q_H] * MPU
    assert acc.max() <= M.uav.max_accel * MPU + 1e-9  # TECS accel limit: 5 m/s²


def test_altitude_held_within_climb_rate():
    q = row()
    tr = fly(q, level(q), 10.0, bank=0.0, alt=100.0)
    climb = np.diff(tr[:, S_ALT]) / q[Q_H]
    assert climb.max() <= M.uav.max_climb_rate + 1e-9
    assert tr[-1, S_ALT] > 60.0 + 0.9 * M.uav.max_climb_rate * 9.0


@pytest.mark.parametrize("wind", [(5.0, 270.0), (5.0, 0.0), (8.0, 135.0)])
def test_heading_hold_drifts_at_the_wind(wind):
    spd, frm = wind
    text = (MISSIONS_DIR / "s4.yaml").read_text().replace(
        "  altitude: 60.0", f"  altitude: 60.0\n  wind: {{speed: {spd}, direction_deg: {frm}}}")
    q = row(parse_mission(text))
    we, wn = q[Q_WIND_E], q[Q_WIND_N]
    # meteorological: from 270 blows toward the east, from 0 toward the south
    want = (-spd * math.sin(math.radians(frm)), -spd * math.cos(math.radians(frm)))
    assert (we * MPU, wn * MPU) == pytest.approx(want, abs=1e-9)
    v = 15.0 / MPU
    s = level(q, v, psi=0.3, wind=(we, wn))
    t_s = 20.0
    tr = fly(q, s, t_s, bank=0.0, v=v, wind=(we, wn))
    drift = (tr[-1, [S_X, S_Y]] - v * t_s * np.array([math.cos(0.3), math.sin(0.3)])) * MPU / t_s
    assert drift == pytest.approx(want, abs=1e-6)
    vg = math.hypot(tr[-1, A_VGX], tr[-1, A_VGY]) * MPU
    air = tr[-1, S_V] * MPU
    assert air == pytest.approx(15.0)
    assert vg != pytest.approx(air, abs=0.5)
    assert math.hypot(tr[-1, A_VGX] * MPU - air * math.cos(0.3),
                      tr[-1, A_VGY] * MPU - air * math.sin(0.3)) == pytest.approx(spd)


def test_guided_course_in_crosswind_tracks_the_course():
    m = calm_mission(wind="{speed: 5, direction_deg: 0, gusts: 0}")
    f = RealisticFleet(m, 1)
    init = np.zeros((1, STATE_DIM))
    init[0, S_ALT], init[0, S_V] = 60.0, 15.0 / MPU
    f.reset(init)
    sp = np.array([[0.0, 15.0 / MPU, 60.0]])  # fly east, wind from the north
    for _ in range(int(60 * HZ)):
        f.step(sp)
    s = f.state[0]
    assert math.atan2(s[A_VGY], s[A_VGX]) == pytest.approx(0.0, abs=math.radians(1))
    assert wrap_angle(s[S_PSI]) > math.radians(10)  # crabbed into the wind (north)


def test_fleet_turns_to_a_new_course_with_lag():
    f = RealisticFleet(M, 2)
    init = np.zeros((2, STATE_DIM))
    init[:, S_ALT], init[:, S_V] = 60.0, 15.0 / MPU
    init[1, S_Y] = 0.5
    f.reset(init)
    sp = np.array([[math.pi / 2, 15.0 / MPU, 60.0]] * 2)
    psi = []
    for _ in range(int(30 * HZ)):
        f.step(sp)
        psi.append(f.state[0, S_PSI])
    psi = np.array(psi)
    assert abs(wrap_angle(psi[-1] - math.pi / 2)) < math.radians(1)
    # a 90° turn at a 60°/s env rate takes 1.5 s; L1 + roll lag take longer
    assert abs(wrap_angle(psi[int(1.5 * HZ)] - math.pi / 2)) > math.radians(20)
    assert np.array_equal(f.state[0, [S_PSI, S_V]], f.state[1, [S_PSI, S_V]])


def test_physics_rate_barely_changes_the_flight():
    """The first-order steps are exact; only the turn's midpoint rule depends on h."""
    ends = []
    for hz in (50.0, 200.0):
        f = RealisticFleet(M, 1, physics_hz=hz)
        init = np.zeros((1, STATE_DIM))
        init[0, S_ALT], init[0, S_V] = 60.0, 12.0 / MPU
        f.reset(init)
        sp = np.array([[2.0, 18.0 / MPU, 70.0]])
        for _ in range(int(10 * hz)):
            f.step(sp)
        ends.append(f.state[0].copy())
    a, b = ends
    assert math.hypot(*(a[[S_X, S_Y]] - b[[S_X, S_Y]])) * MPU < 0.5  # metres after 10 s
    assert abs(wrap_angle(a[S_PSI] - b[S_PSI])) < math.radians(0.5)
    with pytest.raises(ValueError, match="50"):
        RealisticFleet(M, 1, physics_hz=20.0)


def test_held_guided_heading_is_arduplanes_p_controller():
    """MAV_CMD_GUIDED_CHANGE_HEADING: bank = GUIDED_P × error, ≤ atan(accel_limit / g)."""
    q = row()
    v = 15.0 / MPU
    p = math.radians(5000 / 100)  # GUIDED_P 5000 cd of bank per rad
    for err_deg in (5.0, 20.0, 40.0, 170.0):
        b, _, _ = guide(math.radians(err_deg), v, 60.0, 0.0, v, q, LAW_HOLD)
        assert b == pytest.approx(-min(p * math.radians(err_deg), q[Q_BANK_MAX]), rel=1e-9)
    b, _, _ = guide(math.radians(90), v, 60.0, 0.0, v, q, LAW_HOLD, 2.0 / MPU)
    assert b == pytest.approx(-math.atan(2.0 / 9.80665), rel=1e-9)
    # the same error under L1 banks less: L1 caps the error at 90° and scales with speed
    assert abs(guide(math.radians(90), v, 60.0, 0.0, v, q)[0]) < abs(
        guide(math.radians(90), v, 60.0, 0.0, v, q, LAW_HOLD)[0])
