"""TorchRL ``EnvBase`` over :class:`~uavbridge.sim.env.UavEnv`, grouped the way TorchRL's
multi-agent losses and BenchMARL expect (as TorchRL's VMAS wrapper does):

    env = UavTorchRLEnv("s4", num_envs=64, seed=0)       # batch_size [64]
    td = env.rollout(100, policy)                        # td["agents", "observation"]: [64, 100, N, OBS_DIM]

Keys: ``("agents", "observation")`` [E, N, OBS_DIM], ``("agents", "action")`` [E, N, 2] in
[-1, 1], ``("agents", "reward")`` [E, N, 1], the global ``"state"`` [E, state_dim], and
``"done"`` / ``"terminated"`` / ``"truncated"`` [E, 1] for the whole world (every UAV's
episode ends together). Partial resets (``"_reset"``) are served from the env's own
autoreset: the world that ended already holds its next episode, so no step is wasted.

The arrays are copied into the tensordicts once (a collector keeps tensordicts for many
steps; the env's own buffers live for two).
"""

from __future__ import annotations

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from uavbridge.envs.episodes import Episodes
from uavbridge.mission import Mission


class UavTorchRLEnv(EnvBase):
    def __init__(self, mission: Mission | str = "s4", num_envs: int = 1, seed: int | None = None,
                 with_force: bool = False):
        super().__init__(batch_size=torch.Size([num_envs]), device="cpu")
        self.episodes = Episodes(mission, num_envs, seed, with_force)
        self.mission = self.episodes.mission
        env = self.episodes.env
        E, N, O = num_envs, env.num_uavs, env.obs_dim
        self.n_agents = N
        self.group_map = {"agents": [f"uav_{i}" for i in range(N)]}
        self.observation_spec = Composite(
            agents=Composite(observation=Unbounded((E, N, O), dtype=torch.float32), shape=(E, N)),
            state=Unbounded((E, env.state_dim), dtype=torch.float32), shape=(E,))
        self.action_spec = Composite(
            agents=Composite(action=Bounded(-1.0, 1.0, (E, N, 2), dtype=torch.float32),
                             shape=(E, N)), shape=(E,))
        self.reward_spec = Composite(
            agents=Composite(reward=Unbounded((E, N, 1), dtype=torch.float32), shape=(E, N)),
            shape=(E,))
        flag = Categorical(2, (E, 1), dtype=torch.bool)
        self.done_spec = Composite(done=flag.clone(), terminated=flag.clone(),
                                   truncated=flag.clone(), shape=(E,))

    def _obs_td(self, obs: np.ndarray, state: np.ndarray) -> dict:
        E, N = self.batch_size[0], self.n_agents
        return {"agents": TensorDict({"observation": torch.tensor(obs)}, batch_size=(E, N)),
                "state": torch.tensor(state)}

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        mask = None if tensordict is None else tensordict.get("_reset", None)
        obs = self.episodes.reset(None if mask is None else mask.reshape(-1).cpu().numpy())
        E = self.batch_size[0]
        zeros = torch.zeros((E, 1), dtype=torch.bool)
        return TensorDict({**self._obs_td(obs, self.episodes.env.state()), "done": zeros,
                           "terminated": zeros.clone(), "truncated": zeros.clone()},
                          batch_size=self.batch_size)

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        act = tensordict["agents", "action"].detach().cpu().numpy()
        obs, reward, done, info = self.episodes.step(np.clip(act, -1.0, 1.0))
        # the returned obs of a world that ended is its next episode's: hand back its last
        # one (the state of an ended world is already the next episode's; it is not a
        # value target, the episode ended)
        last = np.where(done[:, None, None], info["final_obs"], obs)
        trunc = done & info["truncated"]
        E, N = self.batch_size[0], self.n_agents
        td = self._obs_td(last, self.episodes.env.state())
        td["agents"]["reward"] = torch.tensor(reward).unsqueeze(-1)
        return TensorDict({**td, "done": torch.tensor(done).unsqueeze(-1),
                           "terminated": torch.tensor(done & ~trunc).unsqueeze(-1),
                           "truncated": torch.tensor(trunc).unsqueeze(-1)},
                          batch_size=self.batch_size)

    def _set_seed(self, seed: int | None) -> None:
        if seed is not None:
            self.episodes.reseed(seed)
