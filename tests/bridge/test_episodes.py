"""fly --episodes N: the SITL's scenario reset (MAV_CMD_USER_1) re-draws episode i of the
``eval --episodes N --seed S`` set; fly flies them back to back and summarizes like eval;
an autopilot that refuses the reset fails with one line."""

from __future__ import annotations

import json

import numpy as np

from uavbridge.cli import main
from uavbridge.mission import load_mission
from uavbridge.sim.env import UavEnv
from uavbridge.sim.rollout import episode_slot
from uavbridge.sitl import commands
from uavbridge.mavlink.modes import Mode
from uavbridge.sitl.options import SitlOptions
from uavbridge.sitl.server import Sitl


def test_reset_draws_the_eval_episode():
    m = load_mission("s4")
    sitl = Sitl(SitlOptions(n=6, mission="s4", quiet=True, gcs_port=0, api_port_base=0,
                            local_port_base=0, tracker_port=0))
    env = UavEnv(m, num_envs=5, seed=11)  # eval --episodes 5 --seed 11: episode i = env i
    for i in (0, 3, 4):
        sitl.reset_episode(i, 5, 11)
        assert np.array_equal(sitl.states, env.uav[i]) and np.array_equal(sitl.world.tgt, env.tgt[i])
        assert np.array_equal(sitl.world.obst_ok, env.obst_ok[i])
        assert np.array_equal(sitl.world.obst[sitl.world.obst_ok], env.obst[i][env.obst_ok[i]])
        assert all(ap.mode is Mode.LOITER and ap.armed for ap in sitl.aps)
        assert sitl.episode == (i, 5, 11) and sitl.frozen_until is not None
    assert episode_slot(1030, 2000) == (6, 1) and episode_slot(3, 5) == (3, 0)


def test_fly_episodes_back_to_back(sitl_env, capsys, tmp_path):
    # the env twin: under the default randomized world an episode can end over the fence,
    # and that vehicle then flies RTL, not LOITER
    sitl, connect, _ = sitl_env(start="ground", speedup=20.0, fidelity="env")
    rc = main(["fly", "--mission", "s3", "--connect", connect, "--episodes", "2", "--seed", "5",
               "--json", "--log", str(tmp_path / "f.mcap")])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0
    sm, reps = out["summary"], out["reports"]
    assert sm["episodes"] == 2 and sm["seed"] == 5 and len(reps) == 2
    assert [r["episode"] for r in reps] == [0, 1] and sitl.episode == (1, 2, 5)
    assert sm["success_rate"] == sum(r["success"] for r in reps) / 2
    assert all(r["steps"] >= 1 and not r["lost"] for r in reps)
    assert (tmp_path / "f.ep0.mcap").stat().st_size > 1000 and (tmp_path / "f.ep1.mcap").is_file()
    assert all(ap.mode is Mode.LOITER for ap in sitl.aps)


def test_autopilot_without_the_reset_is_one_line(sitl_env, capsys, monkeypatch):
    monkeypatch.delitem(commands._HANDLERS, commands.SCENARIO_RESET)  # as real ArduPilot / PX4
    sitl, connect, _ = sitl_env(start="air")
    rc = main(["fly", "--mission", "s3", "--connect", connect, "--episodes", "3"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "MAV_CMD_USER_1" in err[0] and "UNSUPPORTED" in err[0]
    assert all(not ap.mode is Mode.GUIDED for ap in sitl.aps)  # nothing was flown
