"""Fleet.fill_kin: what the bridge's shield reads of each vehicle beyond its position."""

from __future__ import annotations

import math
import time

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


def _adsb(geo, x, y, yaw_deg, speed_mps, tslc=0):
    lat, lon = (round(d * 1e7) for d in geo.to_latlon(x, y))
    flags = mav.ADSB_FLAGS_VALID_COORDS | mav.ADSB_FLAGS_VALID_HEADING | mav.ADSB_FLAGS_VALID_VELOCITY
    return mav.MAVLink_adsb_vehicle_message(0xAB0000, lat, lon, mav.ADSB_ALTITUDE_TYPE_GEOMETRIC, 0,
                                            round(yaw_deg * 100), round(speed_mps * 100), 0,
                                            b"TGT0", mav.ADSB_EMITTER_TYPE_SERVICE_SURFACE, tslc,
                                            flags, 0)


def _clock(f, geo, t):
    lat, lon = (round(d * 1e7) for d in geo.to_latlon(0.0, 0.0))
    f.ingest(0, mav.MAVLink_global_position_int_message(round(t * 1e3), lat, lon, 60000, 60000,
                                                        0, 0, 0, 0), 0.0)


def test_fill_carries_a_target_from_its_report_to_the_decision_instant():
    geo = Geo(47.0, 8.0, 0.0, 250.0)
    f = Fleet(1, 1, geo)
    _clock(f, geo, 10.0)
    f.ingest(-1, _adsb(geo, 0.2, 0.1, 90.0, 5.0), 0.0)  # heading east (compass 90°), 5 m/s
    _clock(f, geo, 10.4)
    uav, uav_ok = np.zeros((1, 6)), np.zeros(1, bool)
    tgt, tgt_ok = np.zeros((1, 6)), np.zeros(1, bool)
    f.fill(10.4, uav, uav_ok, tgt, tgt_ok)
    assert tgt_ok[0]
    assert math.isclose(tgt[0, 0], 0.2 + 0.4 * 5.0 / geo.mpu, abs_tol=2e-5)  # 2 m east (lat/lon: mm)
    assert math.isclose(tgt[0, 1], 0.1, abs_tol=2e-5)
    # a report the tracker heard a second before it sent it is a second older
    f.ingest(-1, _adsb(geo, 0.2, 0.1, 0.0, 5.0, tslc=1), 0.0)  # heading north
    f.fill(10.4, uav, uav_ok, tgt, tgt_ok)
    assert math.isclose(tgt[0, 1], 0.1 + 1.0 * 5.0 / geo.mpu, abs_tol=2e-5)
    assert math.isclose(f.ages(10.4)[1][0], 1.0)


def test_fill_carries_a_turning_vehicles_heading_along_its_yaw_rate():
    geo = Geo(47.0, 8.0, 0.0, 250.0)
    f = Fleet(1, 0, geo)
    lat, lon = (round(d * 1e7) for d in geo.to_latlon(0.0, 0.0))
    # heading north (compass 0° → ψ = π/2), turning right (clockwise) at 0.5 rad/s
    f.ingest(0, mav.MAVLink_global_position_int_message(10000, lat, lon, 60000, 60000,
                                                        1500, 0, 0, 0), time.monotonic())
    f.ingest(0, mav.MAVLink_attitude_message(10000, 0.4, 0.0, 0.0, 0.0, 0.0, 0.5), time.monotonic())
    uav, ok = np.zeros((1, 6)), np.zeros(1, bool)
    f.fill(10.1, uav, ok, np.zeros((0, 6)), np.zeros(0, bool))
    assert ok[0] and math.isclose(uav[0, 3], math.pi / 2 - 0.05, abs_tol=1e-9)
    f.fill(10.0, uav, ok, np.zeros((0, 6)), np.zeros(0, bool))  # the sample's own instant: as sent
    assert uav[0, 3] == f.pos[0, 3]
