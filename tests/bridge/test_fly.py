"""fly end to end against the SITL: ArduPilot from the ground, PX4 from the air, the log,
replay, the CLI's errors."""

from __future__ import annotations

import json

import pytest
from bridge_helpers import fly

from uavbridge.bridge.mcaplog import FlightLog, read
from uavbridge.bridge.replay import render
from uavbridge.cli import main
from uavbridge.mavlink.modes import Mode


def test_ardupilot_from_ground_with_log_and_replay(sitl_env, tmp_path):
    sitl, connect, _ = sitl_env(speedup=20.0)
    for ap in sitl.aps:  # a vehicle left loitering past the bound would be sent home (RTL)
        ap.params.set_key("fence_action", 0)  # by the fence while the test reads the log
    log = FlightLog(str(tmp_path / "f.mcap"))
    r = fly(connect, log=log, max_steps=30)
    log.close()
    assert r["profile"] == "ardupilot"
    assert r["outcome"] in ("success", "timeout", "collision", "out_of_bounds")
    assert r["steps"] >= 1 and r["latency_ms"]["n"] == r["steps"]
    assert len(r["links"]) == 3 and all(s["rx_msgs"] > 0 and not s["lost"] for s in r["links"])
    assert r["min_separation_m"] is not None
    modes = [ap.mode for ap in sitl.aps]
    assert all(m is Mode.LOITER for m in modes), (modes, r["notes"])  # left loitering
    topics = {t for t, _, _ in read(str(tmp_path / "f.mcap"))}
    assert {"/bridge/meta", "/bridge/step", "/bridge/report", "/mavlink/in", "/mavlink/out",
            "/vehicle/1/fix", "/target/0/fix", "/scene"} <= topics
    assert r["shield"] and r["shield_decisions"] == 3 * r["steps"]  # the default: on
    steps = [d for _, _, d in read(str(tmp_path / "f.mcap"), {"/bridge/step"}) if d["action"]]
    assert all(len(d["shield_active"]) == 3 and len(d["shield_dpsi_deg"]) == 3 for d in steps)
    assert sum(sum(d["shield_active"]) for d in steps) == r["shield_interventions"]
    fl = render(str(tmp_path / "f.mcap"), str(tmp_path / "f.png"))
    assert (tmp_path / "f.png").stat().st_size > 1000 and len(fl["steps"]) == r["steps"] + 1


def test_px4_offboard_from_air(sitl_env):
    sitl, connect, _ = sitl_env(profile="px4", start="air")
    r = fly(connect, max_steps=10)
    assert r["profile"] == "px4" and r["steps"] >= 1
    assert r["outcome"] in ("timeout", "success", "collision", "out_of_bounds")
    assert all(ap.mode is Mode.LOITER for ap in sitl.aps)


def test_no_vehicles_is_one_line_error(capsys):
    from uavbridge.sitl.thread import free_udp_port
    rc = main(["fly", "--mission", "s3", "--connect", f"udpin:127.0.0.1:{free_udp_port()}",
               "--heartbeat-timeout", "0.5"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "HEARTBEAT" in err[0]


@pytest.mark.parametrize("args,needle", [
    (["fly", "--connect", "tcp:1.2.3.4:5"], "--connect"),
    (["fly", "--episodes", "0"], "--episodes"),
    (["fly", "--seed", "-1"], "--seed"),
    (["fly", "--policy", "nonexistent.pt"], "nonexistent.pt"),
    (["replay", "nope.mcap", "--png", "x.png"], "nope.mcap"),
])
def test_user_errors(args, needle, capsys):
    assert main(args) == 2
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err


def test_json_report(sitl_env, capsys):
    sitl, connect, _ = sitl_env(start="air", speedup=20.0)
    rc = main(["fly", "--mission", "s3", "--connect", connect, "--json", "--end", "rtl",
               "--shield", "off"])
    rep = json.loads(capsys.readouterr().out)
    assert rc == (0 if rep["success"] else 1)
    assert rep["shield"] is False and rep["shield_decisions"] == 0 and rep["shield_rate"] == 0
    assert rep["end_mode"] == "rtl" and all(ap.mode is Mode.RTL for ap in sitl.aps)


def test_demo_writes_log_and_picture(tmp_path, monkeypatch, capsys):
    # the README's main job: s3 on the realistic SITL in a 5 m/s wind with gusts, the
    # shipped s3_real.pt, succeeds (exit 0) — lockstep makes it the same flight at any
    # speedup and machine load (121 steps)
    monkeypatch.chdir(tmp_path)
    rc = main(["demo", "--json"])
    rep = json.loads(capsys.readouterr().out)
    assert rep["mission"] == "s3" and "s3_real.pt" in rep["policy"], rep["policy"]
    assert rc == 0 and rep["success"], (rep["outcome"], rep["steps"], rep["notes"])
    assert rep["sitl"]["fidelity"] == "real" and rep["sitl"]["wind_mps"] == 5.0
    assert rep["sitl"]["gusts_mps"] == 1.5
    assert not any("lockstep" in n for n in rep["notes"]), rep["notes"]
    assert (tmp_path / "flight.mcap").stat().st_size > 10_000
    assert (tmp_path / "flight.png").stat().st_size > 1000
    assert main(["replay", "flight.mcap", "--gif", "f.gif", "--frames", "8"]) == 0
    assert (tmp_path / "f.gif").stat().st_size > 1000


def test_demo_env_twin_and_its_weather_options(tmp_path, monkeypatch, capsys):
    # the env twin: s4 with the shipped s4.pt, the env's own step, succeeds (56 steps)
    monkeypatch.chdir(tmp_path)
    rc = main(["demo", "--json", "--mission", "s4", "--fidelity", "env", "--speedup", "50"])
    rep = json.loads(capsys.readouterr().out)
    assert rep["sitl"]["fidelity"] == "env" and "s4.pt" in rep["policy"], rep
    assert rc == 0 and rep["success"], (rep["outcome"], rep["steps"], rep["notes"])
    assert main(["demo", "--fidelity", "env", "--wind", "3"]) == 2
    assert "--fidelity real" in capsys.readouterr().err


def test_checkpoint_policy_flies(sitl_env):
    from pathlib import Path

    from uavbridge.policies.checkpoint import resolve_policy_path
    if not Path(resolve_policy_path("s3.pt")).is_file():
        pytest.skip("no shipped s3.pt")
    sitl, connect, _ = sitl_env(start="air", speedup=20.0)
    r = fly(connect, policy="s3.pt", max_steps=10)
    assert "s3.pt" in r["policy"] and r["steps"] >= 1


def test_checkpoint_for_another_mission_is_refused(capsys):
    from pathlib import Path

    from uavbridge.policies.checkpoint import resolve_policy_path
    if not Path(resolve_policy_path("s3.pt")).is_file():
        pytest.skip("no shipped s3.pt")
    assert main(["fly", "--policy", "s3.pt", "--mission", "s4"]) == 2
    assert "s3" in capsys.readouterr().err


def test_per_vehicle_api_ports_scheme(sitl_env):
    from uavbridge.sitl.thread import free_udp_port
    base = free_udp_port(3)
    sitl, _, _ = sitl_env(start="air", api_port_base=base, speedup=20.0)
    r = fly(f"udpin:127.0.0.1:{base}+", max_steps=4)
    assert r["steps"] == 4 and all(s["rx_msgs"] > 0 for s in r["links"])


def test_udpout_to_vehicle_ports(sitl_env):
    # The SITL's tracker streams only to its configured ports, not to peers it learned, so
    # over udpout the bridge hears no targets: it says so and flies on with them absent.
    sitl, _, _ = sitl_env(start="air", speedup=2.0)
    urls = ",".join(f"udpout:127.0.0.1:{ep.addr[1]}" for ep in sitl.endpoints)
    r = fly(urls, max_steps=2)
    assert r["steps"] >= 1 and all(s["rx_msgs"] > 0 for s in r["links"])
    assert any("targets heard" in n for n in r["notes"])


def test_px4_from_the_ground(sitl_env):
    sitl, connect, _ = sitl_env(speedup=10.0, profile="px4")  # from the ground: takeoff too
    r = fly(connect, max_steps=6)
    assert r["steps"] == 6 and r["profile"] == "px4", (r["outcome"], r["notes"])


def test_critic_channel_and_policy_metadata(sitl_env, tmp_path):
    import math

    import numpy as np
    import torch

    from uavbridge.bridge.mcaplog import read_metadata
    from uavbridge.bridge.policy import critic2
    from uavbridge.sim.apf import q_f
    sitl, connect, _ = sitl_env(start="air", speedup=20.0)
    log = FlightLog(str(tmp_path / "f.mcap"))
    r = fly(connect, policy="s3.pt", log=log, max_steps=8)
    log.close()
    rows = [m for t, _, m in read(str(tmp_path / "f.mcap"), {"/bridge/critic"})]
    assert len(rows) == r["steps"] >= 1
    for m in rows:
        assert len(m["q_f"]) == 3 and len(m["force"]) == 3
        assert all(q is not None and math.isfinite(q) and q <= 1e-9 for q in m["q_f"])
        assert all(math.isfinite(x) for f in m["force"] for x in f)
    meta = read_metadata(str(tmp_path / "f.mcap"))["uavbridge.policy"]
    assert meta["algo"] == "mcddpg" and "beta" in meta and "s3.pt" in meta["label"]
    rng = np.random.default_rng(0)  # the bridge's numpy Critic2 is sim.apf.q_f
    f, a = rng.normal(size=(50, 2)) * 3, rng.uniform(-1, 1, (50, 2))
    assert np.allclose(critic2(f, a), q_f(torch.from_numpy(f), torch.from_numpy(a)).numpy())
