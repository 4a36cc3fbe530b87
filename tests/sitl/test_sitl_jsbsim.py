"""``uavbridge sitl --model jsbsim``: the 6-DOF airframe behind the same MAVLink surface; a
diverged vehicle is reported crashed and the others fly on."""

import math

import pytest
from pymavlink.dialects.v20 import ardupilotmega as A

pytest.importorskip("jsbsim", reason="jsbsim not installed: pip install 'uavbridge[jsbsim]'")

from uavbridge.mission import MISSIONS_DIR  # noqa: E402
from uavbridge.sim.realism_params import Q_WIND_E  # noqa: E402
from uavbridge.sim.wind import WS_E  # noqa: E402

VARIANT = str(MISSIONS_DIR / "variants" / "s4_aerosonde.yaml")  # the Aerosonde's 20-30 m/s


def test_jsbsim_vehicles_fly_the_mission_in_wind(sitl_factory):
    sitl, gcs = sitl_factory(n=2, mission=VARIANT, start="air", speedup=5.0, model="jsbsim",
                             wind=5.0, wind_dir=270.0)
    gcs.collect(2.0)  # 10 s of flight: the inner loops trim
    pos = [m for m in gcs.collect(1.0) if m.get_type() == "GLOBAL_POSITION_INT"]
    hud = [m for m in gcs.collect(0.5) if m.get_type() == "VFR_HUD"]
    alt = sitl.mission.world.altitude
    assert pos and hud and not sitl.phys.jsbsim.jsb.crashed.any()
    assert all(abs(m.relative_alt / 1000 - alt) < 5.0 for m in pos)
    assert all(18.0 < m.airspeed < 32.0 for m in hud)
    assert gcs.wait("WIND", 1).speed == pytest.approx(5.0, abs=1e-3)
    # the ground velocity is the air velocity plus the wind (east 5 m/s)
    m, h = gcs.wait("GLOBAL_POSITION_INT", 1), gcs.wait("VFR_HUD", 1)
    hdg = math.radians(m.hdg / 100)
    wn, we = m.vx / 100 - h.airspeed * math.cos(hdg), m.vy / 100 - h.airspeed * math.sin(hdg)
    assert (wn, we) == pytest.approx((0.0, 5.0), abs=2.0)  # 6-DOF: sideslip, gust-free


def test_a_diverged_vehicle_is_reported_crashed_and_the_other_flies_on(sitl_factory):
    sitl, gcs = sitl_factory(n=2, mission=VARIANT, start="air", speedup=5.0, model="jsbsim")
    gcs.collect(0.5)
    fleet = sitl.phys.fleet
    fleet.Q[0, Q_WIND_E] = math.nan  # NaN wind into vehicle 1's FDM
    fleet.wind[0, WS_E] = math.nan
    gcs.wait("STATUSTEXT", 1, lambda m: "Crash" in m.text, timeout=10)
    hb = gcs.wait("HEARTBEAT", 1, lambda m: m.system_status == A.MAV_STATE_EMERGENCY, timeout=5)
    assert not hb.base_mode & A.MAV_MODE_FLAG_SAFETY_ARMED
    assert sitl.aps[0].crashed and not sitl.aps[1].crashed
    before = gcs.wait("GLOBAL_POSITION_INT", 2)
    gcs.collect(1.0)
    after = gcs.wait("GLOBAL_POSITION_INT", 2)
    assert (after.lat, after.lon) != (before.lat, before.lon)  # vehicle 2 flies on
    assert abs(after.relative_alt / 1000 - sitl.mission.world.altitude) < 5.0
