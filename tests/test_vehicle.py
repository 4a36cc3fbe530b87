import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from uavbridge.sim.vehicle import (
    L_AMAX,
    L_VMAX,
    L_VMIN,
    S_ALT,
    S_PSI,
    S_V,
    S_X,
    S_Y,
    STATE_DIM,
    action_to_setpoint,
    max_turn_rate,
    pack_limits,
    step_batch,
    step_one,
    wrap_angle,
)

from uavbridge.mission import load_mission

M = load_mission("s4")
LIM = pack_limits(M.uav, M.world.metres_per_unit)
DT = M.world.dt
# allow_subnormal=False: a native library loaded by other tests in this process (built
# with -ffast-math) may turn on flush-to-zero, and hypothesis refuses subnormals then.
def floats(lo=None, hi=None):
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False, allow_subnormal=False)


f = floats()


@settings(max_examples=300, deadline=None)
@given(x=f.filter(lambda v: abs(v) < 10), psi=floats(-math.pi, math.pi),
       v=floats(float(LIM[L_VMIN]), float(LIM[L_VMAX])), psi_cmd=floats(-10, 10),
       v_cmd=floats(-1, 1), alt=floats(0, 200), alt_cmd=floats(-100, 500))
def test_limits_never_exceeded(x, psi, v, psi_cmd, v_cmd, alt, alt_cmd):
    s = np.array([x, -x, alt, psi, v, 0.0])
    step_one(s, psi_cmd, v_cmd, alt_cmd, LIM, DT)
    assert LIM[L_VMIN] - 1e-12 <= s[S_V] <= LIM[L_VMAX] + 1e-12
    assert abs(s[S_V] - v) <= LIM[L_AMAX] * DT + 1e-12
    assert abs(wrap_angle(s[S_PSI] - psi)) <= max_turn_rate(s[S_V], LIM) * DT + 1e-9
    assert abs(s[S_ALT] - alt) <= M.uav.max_climb_rate * DT + 1e-9
    assert math.hypot(s[S_X] - x, s[S_Y] + x) <= LIM[L_VMAX] * DT + 1e-12


def test_bank_limit_caps_turn_rate_at_speed():
    w_fast = max_turn_rate(LIM[L_VMAX], LIM)
    g = 9.80665
    v_mps = LIM[L_VMAX] * M.world.metres_per_unit
    assert math.isclose(w_fast, min(math.radians(M.uav.max_turn_rate_deg),
                                    g * math.tan(math.radians(M.uav.max_bank_deg)) / v_mps))
    assert max_turn_rate(LIM[L_VMIN], LIM) >= w_fast


def test_fixed_wing_never_hovers():
    s = np.array([0.0, 0.0, 60.0, 0.0, LIM[L_VMIN], 0.0])
    for _ in range(20):
        step_one(s, 0.0, 0.0, 60.0, LIM, DT)
    assert s[S_V] == LIM[L_VMIN] and s[S_X] > 0


def test_constant_turn_flies_a_circle():
    w = max_turn_rate(LIM[L_VMIN], LIM)
    s = np.array([0.0, 0.0, 60.0, 0.0, LIM[L_VMIN], 0.0])
    pts = []
    n = int(round(2 * math.pi / (w * DT)))
    for _ in range(n):
        step_one(s, s[S_PSI] + 1.0, LIM[L_VMIN], 60.0, LIM, DT)  # hard left
        pts.append((s[S_X], s[S_Y]))
    r = LIM[L_VMIN] / w
    pts = np.array(pts)
    centre = pts.mean(0)  # one full turn: the points are evenly spread
    radii = np.linalg.norm(pts - centre, axis=1)
    assert np.ptp(radii) < 1e-9 * r  # a true circle...
    # ...whose radius the midpoint rule overestimates by ≈ (wΔt)²/24 (1.1 % at 30°/step)
    assert math.isclose(radii[0], r, rel_tol=(w * DT) ** 2 / 24 * 1.1)
    assert np.allclose(centre, [0.0, r], atol=0.05 * r)


def test_action_mapping():
    assert action_to_setpoint(0.0, 1.0, 0.3, LIM) == (math.pi / 2, LIM[L_VMAX])
    psi, v = action_to_setpoint(0.0, 0.0, 0.3, LIM)
    assert psi == 0.3 and v == LIM[L_VMIN]
    _, v = action_to_setpoint(-0.5, 0.0, 0.0, LIM)
    assert math.isclose(v, LIM[L_VMIN] + 0.5 * (LIM[L_VMAX] - LIM[L_VMIN]))
    _, v = action_to_setpoint(1.0, 1.0, 0.0, LIM)
    assert v == LIM[L_VMAX]


def test_batch_equals_one_by_one():
    rng = np.random.default_rng(0)
    states = np.zeros((7, STATE_DIM))
    states[:, S_V] = LIM[L_VMIN]
    sp = np.stack([rng.uniform(-3, 3, 7), rng.uniform(0, 1, 7), rng.uniform(0, 100, 7)], 1)
    ref = states.copy()
    step_batch(states, sp, LIM, DT)
    for i in range(7):
        step_one(ref[i], sp[i, 0], sp[i, 1], sp[i, 2], LIM, DT)
    assert np.array_equal(states, ref)
