"""The realistic SITL over MAVLink: wind (drift, crab, airspeed vs groundspeed, WIND and
WIND_COV), realism parameters under autopilot names and their round trip, fidelity twin."""

import math

import pytest
from pymavlink.dialects.v20 import ardupilotmega as A

from uavbridge.sitl.options import OptionError, SitlOptions
from uavbridge.sitl.server import Sitl

GUIDED, LOITER = 15, 12


def _guided_course(gcs, course_deg):
    gcs.set_param(0, "FENCE_ENABLE", 0, A.MAV_PARAM_TYPE_INT8)  # the course crosses obstacles
    assert gcs.command(0, A.MAV_CMD_DO_SET_MODE, 1, GUIDED) == A.MAV_RESULT_ACCEPTED
    assert gcs.command(0, A.MAV_CMD_GUIDED_CHANGE_HEADING, 0, course_deg, 8.0) == A.MAV_RESULT_ACCEPTED
    gcs.wait("GPS_RAW_INT", 1, lambda m: abs(m.cog / 100 - course_deg) < 1.0, timeout=20)


def test_crosswind_flight_crabs_and_reports_air_and_ground_speed(sitl_factory):
    sitl, gcs = sitl_factory(n=1, start="air", speedup=20.0, wind=5.0, wind_dir=0.0,
                               gusts=0.0)
    _guided_course(gcs, 90.0)  # east, the wind from the north
    gcs.collect(0.5)  # settle
    cruise = sitl.aps[0].cruise_mps()
    hud = [m for m in gcs.collect(1.0) if m.get_type() == "VFR_HUD"]
    pos = [m for m in gcs.collect(0.5) if m.get_type() == "GLOBAL_POSITION_INT"]
    assert hud and pos
    crab = math.degrees(math.asin(5.0 / cruise))
    for m in hud:
        assert m.airspeed == pytest.approx(cruise, abs=0.3)
        assert m.groundspeed == pytest.approx(math.sqrt(cruise ** 2 - 25.0), abs=0.3)
        assert abs(m.heading - (90.0 - crab)) <= 2  # nose into the wind
    for m in pos:  # GLOBAL_POSITION_INT velocity is the ground velocity
        assert m.vx / 100 == pytest.approx(0.0, abs=0.3)
        assert m.vy / 100 == pytest.approx(math.sqrt(cruise ** 2 - 25.0), abs=0.3)
    w = gcs.wait("WIND", 1)
    assert w.speed == pytest.approx(5.0, abs=1e-3) and min(w.direction, 360 - w.direction) < 0.5


def test_guided_heading_without_an_acceleration_limit_barely_banks(sitl_factory):
    # ArduPlane floors MAV_CMD_GUIDED_CHANGE_HEADING's param3 at 0.05 m/s²: atan(0.05 / g)
    sitl, gcs = sitl_factory(n=1, start="air", speedup=20.0)
    gcs.set_param(0, "FENCE_ENABLE", 0, A.MAV_PARAM_TYPE_INT8)
    assert gcs.command(0, A.MAV_CMD_DO_SET_MODE, 1, GUIDED) == A.MAV_RESULT_ACCEPTED
    hdg = gcs.wait("VFR_HUD", 1).heading
    assert gcs.command(0, A.MAV_CMD_GUIDED_CHANGE_HEADING, 0, (hdg + 90) % 360, 0) == 0
    gcs.collect(1.0)  # 20 s: the loiter bank rolls out
    roll = [abs(m.roll) for m in gcs.collect(0.5) if m.get_type() == "ATTITUDE"]
    assert roll and max(roll) <= math.atan(0.05 / 9.80665) + 1e-6
    assert gcs.command(0, A.MAV_CMD_GUIDED_CHANGE_HEADING, 0, (hdg + 90) % 360, 8.0) == 0
    roll = [abs(m.roll) for m in gcs.collect(0.3) if m.get_type() == "ATTITUDE"]
    assert max(roll) > math.radians(20)  # a turn at up to atan(8 / g) = 39°
    gcs.wait("VFR_HUD", 1, lambda m: abs((m.heading - hdg - 90 + 180) % 360 - 180) <= 2)


def test_heading_hold_drifts_at_the_wind_speed(sitl_factory):
    sitl, gcs = sitl_factory(n=1, start="air", speedup=20.0, wind=6.0, wind_dir=270.0,
                               gusts=0.0)
    _guided_course(gcs, 0.0)
    gcs.collect(0.5)
    # the nose points north-west of north, the track is north: the west wind pushes east and
    # the crab cancels it; take the crab out and what is left is the wind
    m = gcs.wait("GLOBAL_POSITION_INT", 1)
    hud = gcs.wait("VFR_HUD", 1)
    hdg = math.radians(m.hdg / 100)
    air_n, air_e = hud.airspeed * math.cos(hdg), hud.airspeed * math.sin(hdg)
    assert (m.vx / 100 - air_n, m.vy / 100 - air_e) == pytest.approx((0.0, 6.0), abs=0.35)


def test_realism_params_round_trip_and_change_the_flight(sitl_factory):
    sitl, gcs = sitl_factory(n=1, start="air", speedup=20.0, wind=4.0, wind_dir=90.0,
                               gusts=0.0)
    # fixed by the options, the mission's defaults, and drawn from their default ranges
    for name, lo, hi in (("SIM_WIND_SPD", 4.0, 4.0), ("SIM_WIND_DIR", 90.0, 90.0),
                         ("RLL2SRV_TCONST", 0.3, 0.8), ("NAVL1_PERIOD", 17.0, 17.0),
                         ("SIM_GPS_LAG_MS", 100.0, 250.0), ("SIM_GPS_HZ", 5.0, 5.0)):
        gcs.send(0, A.MAVLink_param_request_read_message(1, 1, name.encode(), -1))
        got = gcs.wait("PARAM_VALUE", 1, lambda m, n=name: m.param_id == n)
        assert lo - 1e-4 <= got.param_value <= hi + 1e-4, name
    roll = [abs(m.roll) for m in gcs.collect(1.5) if m.get_type() == "ATTITUDE"]
    assert max(roll) > math.radians(20)  # loitering banks hard
    back = gcs.set_param(0, "LIM_ROLL_CD", 1500, A.MAV_PARAM_TYPE_INT16)
    assert back.param_value == 1500
    gcs.collect(0.5)
    roll = [abs(m.roll) for m in gcs.collect(1.5) if m.get_type() == "ATTITUDE"]
    assert max(roll) <= math.radians(15) + 1e-6
    assert gcs.set_param(0, "SIM_WIND_SPD", 7.5).param_value == pytest.approx(7.5)
    gcs.collect(0.2)
    assert gcs.wait("WIND", 1, timeout=5).speed == pytest.approx(7.5, abs=1e-3)
    assert sitl.phys.wind_ne(0)[1] == pytest.approx(-7.5)  # from the east: blows west


def test_px4_reports_wind_cov_and_its_own_names(sitl_factory):
    sitl, gcs = sitl_factory(n=1, profile="px4", start="air", speedup=10.0, wind=5.0,
                             wind_dir=270.0, gusts=0.0)
    w = gcs.wait("WIND_COV", 1)
    assert (w.wind_x, w.wind_y) == pytest.approx((0.0, 5.0), abs=1e-3)  # NED, blowing east
    for name, lo, hi in (("FW_R_TC", 0.3, 0.8), ("NPFG_PERIOD", 10.0, 10.0),
                         ("FW_R_LIM", 60.0, 60.0)):
        gcs.send(0, A.MAVLink_param_request_read_message(1, 1, name.encode(), -1))
        got = gcs.wait("PARAM_VALUE", 1, lambda m, n=name: m.param_id == n)
        assert lo - 1e-4 <= got.param_value <= hi + 1e-4, name
    assert not any(m.get_type() == "WIND" for m in gcs.collect(1.5))


def test_env_twin_is_calm_and_has_no_realism_params(sitl_factory):
    sitl, gcs = sitl_factory(n=1, start="air", fidelity="env")
    w = gcs.wait("WIND", 1)
    assert w.speed == 0.0
    assert sitl.aps[0].params.lookup("SIM_WIND_SPD") is None
    assert sitl.aps[0].params.lookup("LIM_ROLL_CD") is None


@pytest.mark.parametrize("kw, flag", [({"model": "x"}, "--model"), ({"wind": 50.0}, "--wind"),
                                      ({"wind_dir": -5.0}, "--wind-dir"), ({"gusts": 11.0}, "--gusts"),
                                      ({"fidelity": "exact"}, "--fidelity"),
                                      ({"fidelity": "env", "wind": 3.0}, "--wind")])
def test_bad_options_name_the_flag(kw, flag):
    with pytest.raises(OptionError, match=flag):
        Sitl(SitlOptions(n=1, gcs_port=0, api_port_base=0, local_port_base=0, tracker_port=0, **kw))


def test_telemetry_reports_the_sensed_state_lag_behind():
    """GLOBAL_POSITION_INT is the GPS fix: the true position of SIM_GPS_LAG_MS ago."""
    from uavbridge.sitl import telemetry as tm
    sitl = Sitl(SitlOptions(n=1, start="air", quiet=True, gcs_port=0, api_port_base=0,
                            local_port_base=0, tracker_port=0))
    sitl.open()
    try:
        sitl.param_changed(0, "SIM_GPS_HZ", 50.0)       # a fix every tick, to see the lag
        sitl.param_changed(0, "SIM_GPS_LAG_MS", 200.0)  # 10 ticks
        for name in ("SIM_GPS_NOISE", "SIM_WIND_SPD", "SIM_WIND_TURB"):  # drawn by default
            sitl.param_changed(0, name, 0.0)
        assert sitl.aps[0].params.lookup("SIM_GPS_LAG_MS") is not None
        truth = []
        for _ in range(60):
            sitl.step()
            truth.append(sitl.states[0, :2].copy())
        m = sitl.msgs.build(tm.GLOBAL_POSITION_INT, 0)
        x, y = sitl.geo.from_latlon(m.lat * 1e-7, m.lon * 1e-7)
        mpu = sitl.mpu
        assert math.hypot(x - truth[-11][0], y - truth[-11][1]) * mpu < 0.05  # 1e-7° rounding
        assert math.hypot(x - truth[-1][0], y - truth[-1][1]) * mpu > 2.0  # 0.2 s at cruise
    finally:
        sitl.close()


def test_the_autopilots_wind_estimate_is_the_mean_not_the_gusts(sitl_factory):
    """WIND reports the mean wind (an EKF's wind states are too slow for the gusts), as the
    env's sensed wind does (sim/wind_triangle.py); the vehicle itself flies in the gusts."""
    sitl, gcs = sitl_factory(n=1, start="air", speedup=10.0, wind=5.0, wind_dir=90.0, gusts=2.0)
    winds = [m for m in gcs.collect(3.0) if m.get_type() == "WIND"]
    assert len(winds) >= 2
    assert all(m.speed == pytest.approx(5.0, abs=1e-3) for m in winds)
    assert all(m.direction == pytest.approx(90.0, abs=1e-2) for m in winds)
    felt_n, felt_e = sitl.phys.wind_ne(0)
    assert math.hypot(felt_n, felt_e + 5.0) > 1e-3  # gusts on top of 5 m/s blowing west
