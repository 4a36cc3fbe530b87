"""harness/gust_paths.py: path 0 is eval's, another salt changes the gusts and nothing else."""

import numpy as np
import pytest

from uavbridge.harness import gust_paths
from uavbridge.mission import load_mission
from uavbridge.sim.env import UavEnv
from uavbridge.sim.rollout import apf_policy, evaluate
from uavbridge.sitl.physics import with_wind

M = with_wind(load_mission("s3"), 5.0, None, 1.5)


def test_path_zero_is_evals_episodes():
    s, c = gust_paths.fly_path(M, apf_policy, 6, 11, 0)
    e = evaluate(M, apf_policy, 6, 11)
    assert s.mean() == e.success_rate and c.mean() == e.collision_rate


def test_a_salt_rekeys_only_the_gusts():
    a, b = UavEnv(M, num_envs=3, seed=11), UavEnv(M, num_envs=3, seed=11)
    b._real.keys[:, :, 0] ^= np.uint64(gust_paths.SALTS[1])
    # the same worlds, realism draws, initial gusts and sensed rows
    assert np.array_equal(a.uav, b.uav) and np.array_equal(a.tgt, b.tgt)
    assert np.array_equal(a.realism, b.realism) and np.array_equal(a._real.WS, b._real.WS)
    assert np.array_equal(a.obs, b.obs)
    act = np.zeros((3, a.num_uavs, a.action_dim), np.float32)
    a.step(act), b.step(act)
    # the next noisy gust stages (GU, GV1) draw from another stream: every vehicle's differ
    assert (np.abs(a._real.WS[..., :2] - b._real.WS[..., :2]) > 1e-9).all()
    assert np.array_equal(a.tgt, b.tgt)  # targets do not feel the wind


def test_spread_over_paths():
    r = gust_paths.path_spread(M, apf_policy, 6, 11, 3)
    assert len(r["success"]) == 3 and len(r["differ_from_0"]) == 2
    assert r["min"] <= r["mean"] <= r["max"]
    with pytest.raises(ValueError, match="paths"):
        gust_paths.path_spread(M, apf_policy, 6, 11, 1)
