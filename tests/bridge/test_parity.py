"""Parity: the bridge's observation is the env's (same code on the same world), and fly
reaches the same outcomes as eval on the same worlds (small count; bench/parity.py: 50)."""

from __future__ import annotations

import numpy as np

from uavbridge.harness.parity import run_parity
from uavbridge.bridge.worldview import WorldView
from uavbridge.mission import load_mission
from uavbridge.sim.env import UavEnv


def test_observation_of_a_rebuilt_world_is_the_envs():
    m = load_mission("s4")
    env = UavEnv(m, num_envs=1, seed=3, with_force=True, fidelity="env")
    for _ in range(7):
        env.step(np.random.default_rng(0).uniform(-1, 1, (1, 6, 2)).astype(np.float32))
    v = WorldView(m)
    v.uav[:] = env.uav[0]
    v.uav_ok[:] = True
    v.tgt[:] = env.tgt[0]
    v.tgt_ok[:] = True
    v.obst[:] = env.obst[0]
    v.obst_ok[:] = env.obst_ok[0]
    v.geometry()
    obs = v.observe(int(env.hold[0]))
    assert np.array_equal(obs, env.obs[0])
    assert np.array_equal(v.force, env.force[0])


def test_masked_neighbour_is_absent():
    m = load_mission("s4")
    env = UavEnv(m, num_envs=1, seed=0, fidelity="env")
    v = WorldView(m)
    v.uav[:], v.tgt[:], v.obst[:], v.obst_ok[:] = env.uav[0], env.tgt[0], env.obst[0], env.obst_ok[0]
    v.uav_ok[:] = True
    v.uav_ok[2] = False
    v.tgt_ok[:] = True
    v.geometry()
    obs = v.observe(0)
    assert not obs[2].any()
    from uavbridge.sim.obs_spec import UAV_OFF, UAV_W
    for i in (0, 1, 3, 4, 5):
        assert sum(obs[i, UAV_OFF + q * UAV_W] for q in range(4)) == 4  # 4 of the 4 others left


def test_fly_matches_eval_on_the_same_worlds():
    r = run_parity("s3", "apf", [3, 5], speedup=10.0)
    assert r["eval_success"] == 1.0  # both worlds are successes in the env
    assert r["fly_success"] == r["eval_success"], r["rows"]


def test_fly_episodes_matches_eval_on_the_same_set():
    from uavbridge.harness.parity import run_parity_set
    r = run_parity_set("s3", "apf", 2, 7, speedup=10.0)  # eval: both episodes succeed
    assert r["eval_success"] == 1.0 and r["fly_success"] == 1.0, r


def test_lockstep_flight_is_the_envs_step_by_step():
    """tools/trace_diff.py's figures on a short s4 flight: setpoints act at the decision
    instant, the bridge sees the world of that instant (up to telemetry quantization), and
    one SITL period from a state with an action is the env's step from it."""
    from uavbridge.harness.trace import compare, env_trace, summary, wire_trace
    m = load_mission("s4")
    env = env_trace(m, "apf", 0, 1, 4)
    for profile in ("ardupilot", "px4"):
        wire = wire_trace("s4", "apf", 0, 1, 4, speedup=20.0, profile=profile, max_steps=8)
        rows = compare(m, env, wire)
        sm = summary(rows, env, wire)
        assert len(rows) >= 8, sm
        assert sm["apply_ms_max"] == 0.0, (profile, sm)
        assert sm["obs_m_max"] < 0.02 and sm["obs_deg_max"] < 0.01 and sm["obs_tgt_m_max"] < 0.02, sm
        assert sm["model_m_max"] < 1e-3 and sm["model_deg_max"] < 1e-3, (profile, sm)
        assert rows[0]["div_m"] == 0.0 and rows[0]["act_diff"] < 0.01, rows[0]
