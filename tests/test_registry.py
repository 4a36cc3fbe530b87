"""The policy registry: one name → callable table for the env side and the vehicle side."""

from types import SimpleNamespace

import numpy as np
import pytest

from uavbridge.errors import CheckpointError
from uavbridge.mission import load_mission
from uavbridge.policies.registry import BUILTIN, env_policy, is_builtin, vehicle_policy
from uavbridge.sim.apf import apf_action
from uavbridge.sim.env import UavEnv


def test_env_and_vehicle_views_act_alike(ckpt):
    m = load_mission("s3")
    env = UavEnv(m, num_envs=2, seed=3, with_force=True)
    obs = env.reset()
    for name in ("apf", str(ckpt)):
        act_env, meta = env_policy(name, m)
        act_veh, label = vehicle_policy(name, m)
        want = act_env(obs, env)
        got = np.stack([act_veh(SimpleNamespace(obs=obs[e], force=env.force[e]))
                        for e in range(2)])
        np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-6)
        assert act_veh.meta["algo"] == meta["algo"]
    np.testing.assert_allclose(env_policy("apf", m)[0](obs, env), apf_action(env.force))


def test_random_is_seeded_and_bounded():
    m = load_mission("s3")
    env = UavEnv(m, num_envs=3, seed=0)
    obs = env.reset()
    a, b = env_policy("random", m, seed=5)[0], env_policy("random", m, seed=5)[0]
    x = a(obs, env)
    assert np.array_equal(x, b(obs, env)) and x.shape == (3, m.uav.count, 2)
    assert np.abs(x).max() <= 1.0
    assert set(BUILTIN) == {"apf", "random"} and is_builtin("apf") and not is_builtin("s3.pt")


def test_unknown_name_is_a_missing_checkpoint(tmp_path):
    m = load_mission("s3")
    for make in (env_policy, vehicle_policy):
        with pytest.raises(CheckpointError, match="no such policy file"):
            make(str(tmp_path / "nope.pt"), m)
