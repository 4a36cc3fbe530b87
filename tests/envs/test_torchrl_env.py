"""The TorchRL interface: spec check, and TorchRL's own MAPPO pieces (MultiAgentMLP actor
and critic, GAE, ClipPPOLoss, a Collector) for a few updates on it."""

import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("torchrl")

import numpy as np  # noqa: E402
from tensordict.nn import NormalParamExtractor, TensorDictModule  # noqa: E402
from torchrl.collectors import Collector  # noqa: E402
from torchrl.envs.utils import check_env_specs  # noqa: E402
from torchrl.modules import MultiAgentMLP, ProbabilisticActor, TanhNormal  # noqa: E402
from torchrl.objectives import ClipPPOLoss, ValueEstimators  # noqa: E402

from uavbridge.envs.torchrl_env import UavTorchRLEnv  # noqa: E402
from uavbridge.mission import load_mission  # noqa: E402
from uavbridge.sim.env import UavEnv  # noqa: E402


def test_specs_and_zero_action_rollout_match_the_env(mission):
    env = UavTorchRLEnv(mission, num_envs=3, seed=5)
    check_env_specs(env)
    env.set_seed(5)
    ref = UavEnv(mission, num_envs=3, seed=5)
    td = env.rollout(40, break_when_any_done=False)
    N = mission.uav.count
    assert td["agents", "observation"].shape == (3, 40, N, ref.obs_dim)
    # the same episodes as the env itself: compare the first observations and rewards
    np.testing.assert_array_equal(td["agents", "observation"][:, 0].numpy(), ref.obs)
    _, r, _, _ = ref.step(td["agents", "action"][:, 0].numpy())
    np.testing.assert_array_equal(td["next", "agents", "reward"][:, 0, :, 0].numpy(), r)


def test_partial_reset_uses_the_autostarted_episode(mission):
    env = UavTorchRLEnv(mission, num_envs=2, seed=3)
    env.reset()
    td = env.rand_action(env.reset())
    for _ in range(400):
        td = env.step(td)
        if td["next", "done"].any():
            break
        td = env.rand_action(env.step_mdp(td))
    else:
        pytest.fail("no episode ended in 400 random steps")
    ended = td["next", "done"].reshape(-1)
    fresh = env.episodes.env.obs.copy()
    out = env.reset(td["next"].clone().set("_reset", td["next", "done"]))
    obs = out["agents", "observation"].numpy()
    # the ended world starts the episode the env had begun; no world is reset twice
    np.testing.assert_array_equal(obs[ended.numpy()], fresh[ended.numpy()])
    assert not out["done"].any()


def test_torchrl_mappo_updates():
    mission = load_mission("s4")
    torch.manual_seed(0)
    E, frames = 8, 8 * 40
    env = UavTorchRLEnv(mission, num_envs=E, seed=0)
    N, O = env.n_agents, env.episodes.env.obs_dim
    actor_net = torch.nn.Sequential(
        MultiAgentMLP(O, 4, N, centralized=False, share_params=True, depth=1, num_cells=32),
        NormalParamExtractor())
    policy = ProbabilisticActor(
        TensorDictModule(actor_net, in_keys=[("agents", "observation")],
                         out_keys=[("agents", "loc"), ("agents", "scale")]),
        spec=env.full_action_spec["agents", "action"], in_keys=[("agents", "loc"), ("agents", "scale")],
        out_keys=[("agents", "action")], distribution_class=TanhNormal,
        distribution_kwargs={"low": -1.0, "high": 1.0}, return_log_prob=True)
    critic = TensorDictModule(
        MultiAgentMLP(O, 1, N, centralized=True, share_params=True, depth=1, num_cells=32),
        in_keys=[("agents", "observation")], out_keys=[("agents", "state_value")])
    loss = ClipPPOLoss(actor_network=policy, critic_network=critic, entropy_coeff=1e-3,
                       normalize_advantage=False)
    loss.set_keys(reward=("agents", "reward"), action=("agents", "action"),
                  value=("agents", "state_value"), done=("agents", "done"),
                  terminated=("agents", "terminated"))
    loss.make_value_estimator(ValueEstimators.GAE, gamma=0.99, lmbda=0.9)
    opt = torch.optim.Adam(loss.parameters(), 3e-4)
    collector = Collector(env, policy, frames_per_batch=frames, total_frames=3 * frames)
    before = [p.detach().clone() for p in policy.parameters()]
    updates = 0
    for batch in collector:
        for k in ("done", "terminated"):  # the world's flags, one per agent for the loss
            batch.set(("next", "agents", k),
                      batch["next", k].unsqueeze(-1).expand(batch["next", "agents", "reward"].shape))
        with torch.no_grad():
            loss.value_estimator(batch, params=loss.critic_network_params,
                                 target_params=loss.target_critic_network_params)
        out = loss(batch.reshape(-1))
        total = out["loss_objective"] + out["loss_critic"] + out["loss_entropy"]
        assert torch.isfinite(total)
        opt.zero_grad()
        total.backward()
        opt.step()
        updates += 1
    collector.shutdown()
    assert updates == 3
    assert any(not torch.equal(a, b) for a, b in zip(before, policy.parameters()))
