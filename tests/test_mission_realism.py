"""The realism blocks of the mission: defaults, ranges, and the hashes they must not move."""

import pytest

from uavbridge.errors import MissionError
from uavbridge.mission import MISSIONS_DIR, load_mission, parse_mission

TEXT = (MISSIONS_DIR / "s4.yaml").read_text()
ALT = "  altitude: 60.0"


def with_blocks(wind="", response="", sensors=""):
    t = TEXT
    if wind:
        t = t.replace(ALT, f"{ALT}\n  wind: {wind}", 1)
    if response:
        t = t.replace("uav:\n", f"uav:\n  response: {response}\n", 1)
    if sensors:
        t += f"sensors: {sensors}\n"
    return parse_mission(t)


def test_absent_blocks_leave_both_hashes_alone_present_ones_only_the_content_hash():
    m = load_mission("s4")
    assert m.world.wind is None and m.uav.response is None and m.sensors is None
    assert with_blocks().content_hash == m.content_hash
    for kw in ({"wind": "{speed: 3}"}, {"response": "{roll_tau: 0.7}"},
               {"sensors": "{gps_lag_ms: 150}"}):
        b = with_blocks(**kw)
        # a new world (resuming a run checks it); the same actor interface (a checkpoint does)
        assert b.content_hash != m.content_hash and b.flight_hash == m.flight_hash, kw


def test_defaults_are_ardupilots_and_the_randomization_ranges():
    r = with_blocks(response="{}").uav.response
    assert (r.roll_tau.min, r.roll_tau.max) == (0.3, 0.8)  # around RLL2SRV_TCONST's 0.5
    assert (r.l1_period, r.l1_damping) == (17.0, 0.75)     # NAVL1_PERIOD / DAMPING
    assert r.roll_rate_max_deg == 0.0                      # RLL2SRV_RMAX: no limit
    s = with_blocks(sensors="{}").sensors
    assert s.gps_rate_hz == 5.0                            # SIM_GPS_HZ
    assert (s.gps_lag_ms.min, s.gps_lag_ms.max) == (100.0, 250.0)
    assert (s.gps_noise_m.min, s.gps_noise_m.max) == (0.0, 2.0)
    assert (s.setpoint_delay_ms.min, s.setpoint_delay_ms.max) == (0.0, 250.0)
    w = with_blocks(wind="{}").world.wind
    assert (w.speed.min, w.speed.max) == (0.0, 7.0)
    assert (w.direction_deg.min, w.direction_deg.max) == (0.0, 360.0)
    assert (w.gusts.min, w.gusts.max) == (1.2, 2.4)        # Dryden light … moderate


def test_number_or_range():
    w = with_blocks(wind="{speed: 5, direction_deg: [250, 290], gusts: [0.5, 1.5]}").world.wind
    assert (w.speed.min, w.speed.max) == (5.0, 5.0)
    assert (w.direction_deg.min, w.direction_deg.max) == (250.0, 290.0)


@pytest.mark.parametrize("kw, field", [
    ({"wind": "{speed: 41}"}, "world.wind.speed"),
    ({"wind": "{direction_deg: [0, 400]}"}, "world.wind.direction_deg"),
    ({"wind": "{gusts: [1, 2, 3]}"}, "world.wind.gusts"),
    ({"response": "{roll_tau: -0.5}"}, "uav.response.roll_tau"),
    ({"response": "{airspeed_tau: 0}"}, "uav.response.airspeed_tau"),
    ({"sensors": "{gps_noise_m: [0, 80]}"}, "sensors.gps_noise_m"),
    ({"sensors": "{gps_hz: 5}"}, "sensors.gps_hz"),
])
def test_bad_fields_name_themselves_on_one_line(kw, field):
    with pytest.raises(MissionError) as e:
        with_blocks(**kw)
    msg = str(e.value)
    assert f": {field}: " in msg and "\n" not in msg
