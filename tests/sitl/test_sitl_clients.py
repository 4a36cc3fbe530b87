"""Real clients: MAVProxy (headless, scripted over stdin) and MAVSDK 4.x (subprocess)."""

from __future__ import annotations

import os
import queue
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from sitl_client import running_sitl

HERE = Path(__file__).parent
BIN = Path(sys.executable).parent


@pytest.mark.slow
@pytest.mark.skipif(not (BIN / "mavproxy.py").exists(), reason="MAVProxy not installed (scripts/setup.sh)")
def test_mavproxy_headless_sees_vehicles_fetches_params_arms_sets_mode(tmp_path):
    _mavproxy_session(tmp_path)


def _mavproxy_session(tmp_path):
    with running_sitl(n=3) as (sitl, port):
        # --target-system: unpinned, MAVProxy targets whichever vehicle's heartbeat it hears
        # first, so params, arming and mode would go to vehicle 2 or 3 in some runs
        p = subprocess.Popen([str(BIN / "mavproxy.py"), f"--master=udpin:127.0.0.1:{port}",
                              "--target-system=1", "--target-component=1",
                              "--state-basedir", str(tmp_path), "--nowait"], cwd=tmp_path,
                             stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                             text=True)
        lines: queue.Queue = queue.Queue()
        seen: list[str] = []
        threading.Thread(target=lambda: [lines.put(x) for x in p.stdout], daemon=True).start()

        mark = [0]  # each expectation searches only output after the previous match

        def expect(needle: str, timeout: float = 30.0) -> None:
            end = time.monotonic() + timeout
            while True:
                text = "".join(seen)
                k = text.find(needle, mark[0])
                if k >= 0:
                    mark[0] = k + len(needle)
                    return
                try:
                    seen.append(lines.get(timeout=max(0.01, end - time.monotonic())))
                except queue.Empty:
                    raise AssertionError(f"MAVProxy never printed {needle!r}:\n{text[-3000:]}") from None

        def send(cmd: str) -> None:
            p.stdin.write(cmd + "\n")
            p.stdin.flush()

        try:
            for sysid in (1, 2, 3):
                mark[0] = 0
                expect(f"Detected vehicle {sysid}:1")
            mark[0] = 0
            expect("Received 25 parameters")       # fetched on connect (MAVFTP NAKed → PARAM_*)
            send("param show AIRSPEED_MAX")
            expect("AIRSPEED_MAX     20.0")
            send("fence list")
            expect(f"Saved {4 + len(sitl.world.obstacles())} fence items")  # bounds + obstacles
            send("arm throttle")
            expect("COMPONENT_ARM_DISARM: ACCEPTED")
            expect("\nARMED")
            send("mode GUIDED")
            expect("DO_SET_MODE: ACCEPTED")
            expect("GUIDED> ")
            assert sitl.aps[0].armed and sitl.aps[0].mode.value == "GUIDED"
        finally:
            p.kill()
            p.wait(5)


def _mavsdk_available() -> bool:
    import importlib.util
    return importlib.util.find_spec("mavsdk") is not None


@pytest.mark.slow
@pytest.mark.skipif(not _mavsdk_available(), reason="mavsdk not installed (scripts/setup.sh)")
def test_mavsdk_discovery_health_arm_takeoff_mission_param_offboard():
    with running_sitl(n=1, profile="px4") as (sitl, port):
        sitl.aps[0].params.set_key("fence_action", 0)  # the offboard leg may leave the world
        lat, lon = sitl.geo.to_latlon(0.0, -0.5)
        r = subprocess.run([sys.executable, str(HERE / "mavsdk_client.py"), str(port), str(lat), str(lon)],
                           capture_output=True, text=True, timeout=120, env={**os.environ})
        oks = [ln for ln in r.stdout.splitlines() if ln.startswith("OK ")]
        assert r.returncode == 0 and "DONE" in r.stdout, r.stdout + r.stderr[-3000:]
        assert [o.split()[1] for o in oks] == ["discovery", "health_all_ok", "param", "mission", "arm",
                                               "takeoff", "offboard"]
