"""The PettingZoo and Gymnasium interfaces: their API checks, and that both run the env's
own episodes (same observations, rewards, outcomes as ``UavEnv``)."""

import numpy as np
import pytest

pytest.importorskip("pettingzoo")

from gymnasium.utils.env_checker import data_equivalence  # noqa: E402
from gymnasium.vector import AutoresetMode  # noqa: E402
from pettingzoo.test import parallel_api_test  # noqa: E402

from uavbridge.envs.parallel_env import UavParallelEnv  # noqa: E402
from uavbridge.envs.vector_env import UavVectorEnv  # noqa: E402
from uavbridge.sim.env import UavEnv  # noqa: E402


def test_parallel_api(mission):
    parallel_api_test(UavParallelEnv(mission, seed=1), num_cycles=300)


def random_actions(rng, shape):
    return rng.uniform(-1, 1, shape).astype(np.float32)


def test_parallel_env_runs_the_env_episodes(mission):
    pz, ref = UavParallelEnv(mission, seed=3), UavEnv(mission, num_envs=1, seed=3)
    obs, _ = pz.reset()
    rng, ends = np.random.default_rng(0), 0
    for _ in range(600):
        np.testing.assert_array_equal(np.stack([obs[a] for a in pz.possible_agents]), ref.obs[0])
        np.testing.assert_array_equal(pz.state(), ref.state()[0])
        act = random_actions(rng, (1, ref.num_uavs, 2))
        obs, rew, term, trunc, infos = pz.step({a: act[0, i] for i, a in enumerate(pz.agents)})
        r_obs, r_rew, done, info = ref.step(act)
        assert [rew[a] for a in pz.possible_agents] == r_rew[0].tolist()
        assert set(term.values()) == {bool(done[0] and not info["truncated"][0])}
        assert set(trunc.values()) == {bool(info["truncated"][0])}
        if done[0]:
            ends += 1
            np.testing.assert_array_equal(np.stack([obs[a] for a in pz.possible_agents]),
                                          info["final_obs"][0])
            outcome = infos["uav_0"]["outcome"]
            assert info[outcome][0] and pz.agents == []
            with pytest.raises(RuntimeError):
                pz.step({})
            obs, _ = pz.reset()  # the episode the env began, not a skipped one
    assert ends >= 2


def test_reset_seed_restarts_the_episode_stream(mission):
    pz = UavParallelEnv(mission)
    a, _ = pz.reset(seed=11)
    first = {k: v.copy() for k, v in a.items()}
    pz.step({k: np.zeros(2, np.float32) for k in pz.agents})
    b, _ = pz.reset(seed=11)
    assert data_equivalence(first, {k: v.copy() for k, v in b.items()})
    vec = UavVectorEnv(mission, num_envs=3)
    o1 = vec.reset(seed=11)[0].copy()
    vec.step(np.zeros((3, mission.uav.count, 2), np.float32))
    np.testing.assert_array_equal(vec.reset(seed=11)[0], o1)
    # world 0 of a seed is the same world in either interface
    np.testing.assert_array_equal(o1[0, 0], first["uav_0"])


def test_vector_env_follows_same_step_autoreset(mission):
    E = 6
    vec, ref = UavVectorEnv(mission, num_envs=E, seed=2), UavEnv(mission, num_envs=E, seed=2)
    assert vec.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
    obs, _ = vec.reset()
    assert vec.observation_space.contains(obs) and obs.shape == vec.observation_space.shape
    rng, ended = np.random.default_rng(1), np.zeros(E, bool)
    for _ in range(300):
        act = random_actions(rng, vec.action_space.shape)
        obs, rew, term, trunc, info = vec.step(act)
        r_obs, r_rew, done, r_info = ref.step(act)
        np.testing.assert_array_equal(obs, r_obs)
        np.testing.assert_allclose(rew, r_rew.sum(1), rtol=1e-6)
        np.testing.assert_array_equal(info["agent_reward"], r_rew)
        np.testing.assert_array_equal(term | trunc, done)
        np.testing.assert_array_equal(trunc, done & r_info["truncated"])
        np.testing.assert_array_equal(info["_final_obs"], done)
        np.testing.assert_array_equal(info["final_obs"][done], r_info["final_obs"][done])
        ended |= done
    assert ended.sum() >= 2
    # a partial reset through options starts only the masked worlds (a world that ended at
    # the last step is already at its next episode's start, which a reset keeps)
    keep = obs.copy()
    mask = np.zeros(E, bool)
    i = int(np.flatnonzero(~done)[0])
    mask[i] = True
    new, _ = vec.reset(options={"reset_mask": mask})
    np.testing.assert_array_equal(new[~mask], keep[~mask])
    assert not np.array_equal(new[i], keep[i])
    assert vec.state().shape == (E, ref.state_dim)
