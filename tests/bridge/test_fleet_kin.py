"""Fleet.fill_kin: what the bridge's shield reads of each vehicle beyond its position."""

from __future__ import annotations

import math

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mav

from uavbridge.bridge.fleet import Fleet
from uavbridge.mavlink.geo import Geo
from uavbridge.sim.shield import KN_DIM, KN_PHI, KN_PSI_SP, KN_V_SP, KN_VAIR, KN_VX, KN_VY


def test_fill_kin_reads_ground_velocity_bank_airspeed_and_the_last_setpoint():
    geo = Geo(47.0, 8.0, 0.0, 250.0)
    f = Fleet(2, 1, geo)
    lat, lon = (round(d * 1e7) for d in geo.to_latlon(0.1, 0.2))
    # vehicle 1: 10 m/s north, 4 m/s east over ground; banked 20° right; 12 m/s airspeed
    f.ingest(0, mav.MAVLink_global_position_int_message(1000, lat, lon, 60000, 60000,
                                                        1000, 400, 0, 0), 0.0)
    f.ingest(0, mav.MAVLink_attitude_message(1000, math.radians(20), 0, 0, 0, 0, 0), 0.0)
    f.ingest(0, mav.MAVLink_vfr_hud_message(12.0, 10.8, 0, 50, 60, 0), 0.0)
    # vehicle 2: position only — its airspeed is its groundspeed until VFR_HUD is heard
    f.ingest(1, mav.MAVLink_global_position_int_message(1000, lat, lon, 60000, 60000,
                                                        0, 500, 0, 0), 0.0)
    sp = np.array([[0.3, 0.05, 60.0], [-1.0, 0.06, 60.0]])
    kin = np.zeros((2, KN_DIM))
    f.fill_kin(kin, sp)
    mpu = geo.mpu
    assert np.allclose(kin[0, [KN_VX, KN_VY]], [4.0 / mpu, 10.0 / mpu])
    assert math.isclose(kin[0, KN_VAIR], 12.0 / mpu) and math.isclose(kin[0, KN_PHI], math.radians(20))
    assert math.isclose(kin[1, KN_VAIR], 5.0 / mpu) and kin[1, KN_PHI] == 0.0
    assert (kin[:, [KN_PSI_SP, KN_V_SP]] == sp[:, :2]).all()
