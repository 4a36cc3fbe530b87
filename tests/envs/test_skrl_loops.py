"""The PettingZoo and Gymnasium interfaces under a third-party learner: skrl's MAPPO on
``UavParallelEnv`` and skrl's PPO on ``UavVectorEnv``, a few hundred steps each (several
updates), through skrl's own env wrappers and trainer."""

import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("skrl")
pytest.importorskip("pettingzoo")

from skrl.agents.torch.base import ExperimentCfg  # noqa: E402
from skrl.agents.torch.ppo import PPO, PPO_CFG  # noqa: E402
from skrl.envs.wrappers.torch import wrap_env  # noqa: E402
from skrl.memories.torch import RandomMemory  # noqa: E402
from skrl.models.torch import DeterministicMixin, GaussianMixin, Model  # noqa: E402
from skrl.multi_agents.torch.base import ExperimentCfg as MultiExperimentCfg  # noqa: E402
from skrl.multi_agents.torch.mappo import MAPPO, MAPPO_CFG  # noqa: E402
from skrl.trainers.torch import SequentialTrainer  # noqa: E402
from torch import nn  # noqa: E402

from uavbridge.envs.parallel_env import UavParallelEnv  # noqa: E402
from uavbridge.envs.vector_env import UavVectorEnv  # noqa: E402

ROLLOUTS = 32


def _quiet(cls, tmp_path):
    """No TensorBoard files, no checkpoints: the test writes only under tmp_path."""
    return cls(directory=str(tmp_path), write_interval=0, checkpoint_interval=0)


class Policy(GaussianMixin, Model):
    def __init__(self, observation_space, action_space, device):
        Model.__init__(self, observation_space=observation_space, action_space=action_space,
                       device=device)
        GaussianMixin.__init__(self, clip_actions=True)
        self.net = nn.Sequential(nn.Linear(self.num_observations, 32), nn.Tanh(),
                                 nn.Linear(32, self.num_actions), nn.Tanh())
        self.log_std = nn.Parameter(torch.full((self.num_actions,), -1.0))

    def compute(self, inputs, role=""):
        return self.net(inputs["observations"]), {"log_std": self.log_std}


class Value(DeterministicMixin, Model):
    def __init__(self, observation_space, action_space, device, key="observations", space=None):
        Model.__init__(self, observation_space=observation_space, state_space=space,
                       action_space=action_space, device=device)
        DeterministicMixin.__init__(self)
        self.key = key
        n = self.num_states if key == "states" else self.num_observations
        self.net = nn.Sequential(nn.Linear(n, 32), nn.Tanh(), nn.Linear(32, 1))

    def compute(self, inputs, role=""):
        return self.net(inputs[self.key]), {}


def _changed(before, params) -> bool:
    return any(not torch.equal(a, b) for a, b in zip(before, params))


def test_skrl_ppo_on_the_vector_env(tmp_path):
    torch.manual_seed(0)
    env = wrap_env(UavVectorEnv("s4", num_envs=8, seed=0), wrapper="gymnasium")
    assert env.num_envs == 8
    dev = env.device
    models = {"policy": Policy(env.observation_space, env.action_space, dev),
              "value": Value(env.observation_space, env.action_space, dev)}
    agent = PPO(models=models, memory=RandomMemory(memory_size=ROLLOUTS, num_envs=8, device=dev),
                observation_space=env.observation_space, action_space=env.action_space,
                device=dev, cfg=PPO_CFG(rollouts=ROLLOUTS, learning_epochs=2, mini_batches=2,
                            experiment=_quiet(ExperimentCfg, tmp_path)))
    params = list(models["policy"].parameters())
    before = [p.detach().clone() for p in params]
    SequentialTrainer(env=env, agents=agent,
                      cfg={"timesteps": 3 * ROLLOUTS, "headless": True,
                           "disable_progressbar": True, "close_environment_at_exit": False}).train()
    assert _changed(before, params)  # three updates on 8 × 96 fleet steps


def test_skrl_mappo_on_the_parallel_env(tmp_path):
    torch.manual_seed(0)
    env = wrap_env(UavParallelEnv("s4", seed=0), wrapper="pettingzoo")
    dev, agents = env.device, env.possible_agents
    shared_policy = Policy(env.observation_space(agents[0]), env.action_space(agents[0]), dev)
    shared_value = Value(env.observation_space(agents[0]), env.action_space(agents[0]), dev,
                         key="states", space=env.state_space(agents[0]))
    models = {a: {"policy": shared_policy, "value": shared_value} for a in agents}
    memories = {a: RandomMemory(memory_size=ROLLOUTS, device=dev) for a in agents}
    agent = MAPPO(possible_agents=agents, models=models, memories=memories,
                  observation_spaces=env.observation_spaces, state_spaces=env.state_spaces,
                  action_spaces=env.action_spaces, device=dev,
                  cfg=MAPPO_CFG(rollouts=ROLLOUTS, learning_epochs=2, mini_batches=2,
                                experiment=_quiet(MultiExperimentCfg, tmp_path),
                                # skrl 2.1 reads an empty per-agent dict as a key mismatch
                                **{k: {a: {} for a in agents} for k in (
                                    "learning_rate_scheduler_kwargs",
                                    "observation_preprocessor_kwargs",
                                    "state_preprocessor_kwargs", "value_preprocessor_kwargs")}))
    params = list(shared_policy.parameters())
    before = [p.detach().clone() for p in params]
    SequentialTrainer(env=env, agents=agent,
                      cfg={"timesteps": 10 * ROLLOUTS, "headless": True,
                           "disable_progressbar": True, "close_environment_at_exit": False}).train()
    assert _changed(before, params)  # ten updates on 320 steps of one world
