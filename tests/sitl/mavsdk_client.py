"""MAVSDK 4.x (ctypes, no mavsdk_server) client run as a subprocess by test_clients.py.

Usage: mavsdk_client.py PORT LAT LON [--mission-only SYSID] — connects udpin on PORT (the
vehicles stream there), then: discovery, health_all_ok, param get/set, arm, takeoff, mission
upload/download, offboard velocity segment; with ``--mission-only``: discovery of system SYSID
among several and a mission upload/download to it. Prints one ``OK <step>`` line per step;
exits non-zero on failure.
"""

import sys
import time

from mavsdk import ComponentType, Configuration, Mavsdk
from mavsdk.plugins.action import Action
from mavsdk.plugins.mission_raw import MissionItem, MissionRaw
from mavsdk.plugins.offboard import Offboard, VelocityNedYaw
from mavsdk.plugins.param import Param
from mavsdk.plugins.telemetry import FlightMode, Telemetry


def until(cond, timeout, what):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return
        time.sleep(0.1)
    raise SystemExit(f"FAIL {what}")


def _system(m: Mavsdk, sysid: int):
    end = time.monotonic() + 15
    while time.monotonic() < end:
        for s in m.get_systems():
            if s.get_system_id() == sysid and s.has_autopilot():
                return s
        time.sleep(0.1)
    raise SystemExit(f"FAIL discovery of system {sysid}")


def _mission(system, lat: float, lon: float) -> None:
    mr = MissionRaw(system)
    items = [MissionItem(k, 6, 16, 1 if k == 0 else 0, 1, 0, 0, 0, float("nan"),
                         int((lat + 0.001 * k) * 1e7), int(lon * 1e7), 40.0, 0) for k in range(3)]
    mr.upload_mission(items)
    back = mr.download_mission()
    assert [(b.x, b.y, b.command) for b in back] == [(a.x, a.y, a.command) for a in items], back
    print("OK mission", flush=True)


def main() -> None:
    port, lat, lon = int(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3])
    m = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    m.add_any_connection(f"udpin://127.0.0.1:{port}")
    if sys.argv[4:5] == ["--mission-only"]:
        _mission(_system(m, int(sys.argv[5])), lat, lon)
        m.destroy()
        print("DONE", flush=True)
        return
    system = m.first_autopilot(15.0)
    if system is None:
        raise SystemExit("FAIL discovery")
    print("OK discovery", flush=True)
    tel, act, par = Telemetry(system), Action(system), Param(system)
    until(tel.health_all_ok, 20, "health_all_ok")
    print("OK health_all_ok", flush=True)
    par.set_param_float("MIS_TAKEOFF_ALT", 35.0)
    assert abs(par.get_param_float("MIS_TAKEOFF_ALT") - 35.0) < 1e-4
    assert par.get_param_int("MAV_SYS_ID") == 1
    print("OK param", flush=True)
    _mission(system, lat, lon)
    act.arm()
    until(tel.armed, 5, "armed")
    print("OK arm", flush=True)
    act.takeoff()
    until(lambda: tel.position().relative_altitude_m > 25, 30, "takeoff altitude")
    print("OK takeoff", flush=True)
    off = Offboard(system)
    off.set_velocity_ned(VelocityNedYaw(0.0, 15.0, 0.0, 90.0))  # east at 15 m/s
    off.start()
    time.sleep(3.0)
    v = tel.velocity_ned()
    assert abs(v.east_m_s - 15.0) < 1.0 and abs(v.north_m_s) < 1.0, v
    assert FlightMode(tel.flight_mode()) == FlightMode.OFFBOARD, tel.flight_mode()
    off.stop()
    print("OK offboard", flush=True)
    act.disarm_async(lambda *a: None)  # in flight: refused without force, fine
    m.destroy()
    print("DONE", flush=True)


if __name__ == "__main__":
    main()
