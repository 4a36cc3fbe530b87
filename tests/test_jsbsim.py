"""The JSBSim 6-DOF airframe (sim/jsbsim_airframe.py): it takes off, holds altitude and
airspeed, follows a heading change, feels the wind, and a diverged vehicle is flagged
crashed while the others fly on."""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest

pytest.importorskip("jsbsim", reason="jsbsim not installed: pip install 'uavbridge[jsbsim]'")

from uavbridge.errors import UserError  # noqa: E402
from uavbridge.mavlink.geo import Geo  # noqa: E402
from uavbridge.mission import MISSIONS_DIR, load_mission  # noqa: E402
from uavbridge.sim.jsbsim_airframe import JsbsimFleet, Pose  # noqa: E402

GEO = Geo.of(load_mission("s4"))  # env units of 250 m; the fleet speaks metres
TICK = 12  # physics steps per call: a 10 Hz outer loop at 120 Hz physics
V = 22.0


def _wrap(a):
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def _fly(fleet, seconds, demands, wind=None, heading_cmd=None, record=None):
    """Fly ``seconds``; with ``heading_cmd`` (per vehicle, rad), bank demands come from a
    proportional heading hold (positive bank turns clockwise, i.e. decreases ψ)."""
    dem = np.array(demands, float)
    s = fleet.state()
    for _ in range(round(seconds / (TICK * fleet.dt))):
        if heading_cmd is not None:
            err = _wrap(np.asarray(heading_cmd) - s["psi"])
            dem[:, 0] = np.clip(-1.5 * err, -0.7, 0.7)
        s = fleet.step(dem, wind, n_steps=TICK)
        if record is not None:
            record.append(s)
    return s


def _airborne(n=1, **pose):
    fleet = JsbsimFleet(n, geo=GEO)
    for i in range(n):
        fleet.reset(i, Pose(x=100.0 * i, alt=60.0, airspeed=V, **pose))
    return fleet


def test_airborne_start_holds_altitude_and_airspeed():
    fleet = _airborne()
    dem = [[0.0, V, 60.0]]
    _fly(fleet, 5.0, dem)  # the loops trim it
    rec = []
    _fly(fleet, 30.0, dem, record=rec)
    alt = np.array([s["alt"][0] for s in rec])
    vt = np.array([s["vt"][0] for s in rec])
    assert not rec[-1]["crashed"][0]
    assert np.abs(alt - 60.0).max() < 3.0, alt
    assert np.abs(vt - V).max() < 1.5, vt


def test_follows_a_90_degree_heading_change():
    fleet = _airborne(psi=0.5 * math.pi)  # north
    _fly(fleet, 5.0, [[0.0, V, 60.0]], heading_cmd=[0.5 * math.pi])
    target = 0.0  # east: a right turn
    rec = []
    _fly(fleet, 30.0, [[0.0, V, 60.0]], heading_cmd=[target], record=rec)
    err = np.degrees(np.abs([_wrap(s["psi"][0] - target) for s in rec]))
    settled = err[round(15.0 / (TICK * fleet.dt)):]
    assert settled.max() < 5.0, err
    assert max(s["phi"][0] for s in rec) > math.radians(20)  # it banked right to get there
    assert all(abs(s["alt"][0] - 60.0) < 6.0 for s in rec)


def test_airspeed_step():
    fleet = _airborne()
    _fly(fleet, 5.0, [[0.0, V, 60.0]])
    s = _fly(fleet, 30.0, [[0.0, V + 5.0, 60.0]])
    assert abs(s["vt"][0] - (V + 5.0)) < 1.0
    assert abs(s["alt"][0] - 60.0) < 4.0


def test_takes_off_from_the_ground():
    fleet = JsbsimFleet(1, geo=GEO)
    fleet.reset(0, Pose(alt=0.0, psi=0.0, on_ground=True))
    s0 = fleet.state()
    assert s0["alt"][0] < 1.0 and s0["vt"][0] < 1.0
    s = _fly(fleet, 40.0, [[0.0, V, 60.0]])
    assert not s["crashed"][0]
    assert s["alt"][0] > 40.0
    assert s["x"][0] > 200.0 and abs(s["y"][0]) < 0.2 * s["x"][0]  # down the runway, east


def test_ground_velocity_is_airspeed_plus_wind():
    fleet = _airborne(psi=0.0)  # east
    wind = np.array([5.0, 0.0, 0.0])  # air moving north at 5 m/s
    s = _fly(fleet, 20.0, [[0.0, V, 60.0]], wind=wind, heading_cmd=[0.0])
    assert abs(s["vt"][0] - V) < 1.0
    assert abs(s["vn"][0] - 5.0) < 1.0  # drifts north at the wind speed
    assert abs(s["ve"][0] - V) < 1.5
    assert abs(s["gs"][0] - math.hypot(V, 5.0)) < 1.5
    assert abs(s["course"][0] - math.atan2(5.0, V)) < math.radians(4)  # crabbing: track ≠ ψ
    assert abs(s["psi"][0]) < math.radians(4)


def test_vehicle_rows_are_env_units():
    fleet = _airborne(psi=0.25 * math.pi)
    s = _fly(fleet, 3.0, [[0.3, V, 60.0]])
    rows = fleet.vehicle_rows(s)
    assert rows.shape == (1, 6)
    assert rows[0, 0] == pytest.approx(s["x"][0] / 250.0)
    assert rows[0, 4] == pytest.approx(s["vt"][0] / 250.0)
    # a right (clockwise) turn: ψ decreases, at about g·tan(φ)/V
    assert rows[0, 5] == pytest.approx(-9.80665 * math.tan(s["phi"][0]) / V, rel=0.25)


def test_a_diverged_vehicle_is_crashed_and_the_others_fly_on():
    fleet = _airborne(n=2)
    dem = [[0.0, V, 60.0]] * 2
    _fly(fleet, 2.0, dem)
    wind = np.array([[np.nan, 0.0, 0.0], [0.0, 0.0, 0.0]])  # NaN into vehicle 0's FDM
    s = _fly(fleet, 1.0, dem, wind=wind)
    assert s["crashed"].tolist() == [True, False]
    assert all(np.isfinite(v).all() for v in s.values())  # its last finite state stays
    s = _fly(fleet, 10.0, dem, wind=wind)
    assert s["crashed"].tolist() == [True, False]
    assert abs(s["alt"][1] - 60.0) < 3.0 and abs(s["vt"][1] - V) < 1.5
    fleet.reset(0, Pose(alt=60.0, airspeed=V))  # a reset revives it
    s = _fly(fleet, 2.0, dem, wind=np.zeros(3))
    assert s["crashed"].tolist() == [False, False]


def test_flying_into_the_ground_is_a_crash():
    fleet = JsbsimFleet(2, geo=GEO)
    fleet.reset(0, Pose(alt=15.0, airspeed=V))
    fleet.reset(1, Pose(x=200.0, alt=60.0, airspeed=V))
    s = _fly(fleet, 15.0, [[0.0, V, -50.0], [0.0, V, 60.0]])
    assert s["crashed"].tolist() == [True, False]


@pytest.mark.parametrize("name", ["s3", "s4", "s5"])
def test_aerosonde_variant_missions_differ_only_in_the_flight_envelope(name):
    base = load_mission(name)
    var = load_mission(MISSIONS_DIR / "variants" / f"{name}_aerosonde.yaml")
    envelope = {"min_speed", "max_speed", "max_accel", "max_turn_rate_deg", "max_bank_deg"}
    ex = {"name": True, "description": True, "uav": envelope}
    assert var.model_dump(exclude=ex) == base.model_dump(exclude=ex)
    assert var.uav.min_speed > base.uav.min_speed


def test_aerosonde_flies_the_variant_envelope():
    """At the variants' lowest speed and bank limit, and at their top speed, it holds altitude."""
    m = load_mission(MISSIONS_DIR / "variants" / "s4_aerosonde.yaml")
    mpu = m.world.metres_per_unit
    lo, hi, bank = m.uav.min_speed * mpu, m.uav.max_speed * mpu, math.radians(m.uav.max_bank_deg)
    fleet = JsbsimFleet(2, geo=GEO)
    fleet.reset(0, Pose(alt=60.0, airspeed=lo))
    fleet.reset(1, Pose(x=300.0, alt=60.0, airspeed=hi))
    dem = [[bank, lo, 60.0], [-bank, hi, 60.0]]
    rec = []
    _fly(fleet, 20.0, dem, record=rec)
    assert not rec[-1]["crashed"].any()
    assert max(abs(s["alt"] - 60.0).max() for s in rec) < 5.0
    assert abs(rec[-1]["vt"] - [lo, hi]).max() < 1.5


def test_missing_or_broken_airframe_is_a_one_line_user_error(tmp_path):
    with pytest.raises(UserError, match="nope.xml: no such JSBSim airframe"):
        JsbsimFleet(1, tmp_path / "nope.xml", geo=GEO)
    bad = tmp_path / "bad" / "bad.xml"
    bad.parent.mkdir()
    bad.write_text('<?xml version="1.0"?>\n<fdm_config name="bad" version="2.0">\n<metrics>\n')
    with pytest.raises(UserError) as e:
        JsbsimFleet(1, bad, geo=GEO)
    assert str(bad) in str(e.value) and "\n" not in str(e.value)


def test_missing_jsbsim_is_a_user_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "jsbsim", None)  # import jsbsim → ImportError
    with pytest.raises(UserError, match="pip install"):
        JsbsimFleet(1, geo=GEO)
