"""PettingZoo ``ParallelEnv`` over one world of :class:`~uavbridge.sim.env.UavEnv`.

    env = UavParallelEnv("s4")
    obs, infos = env.reset(seed=0)
    while env.agents:
        obs, rew, term, trunc, infos = env.step({a: policy(obs[a]) for a in env.agents})

Agents are ``uav_0 … uav_{N-1}``; all act at once and the episode ends for all of them
together (success, a collision or a UAV out of bounds: terminated — the latter two only
with ``rewards.on_failure: end``; the step limit: truncated; ``infos[agent]["outcome"]`` says which), after which ``agents`` is empty until
``reset``. Observations are views of the env's buffers (no copy), valid until the step
after next, as ``UavEnv``'s are. ``state()`` is the global state of the centralized critics.
"""

from __future__ import annotations

import numpy as np
from pettingzoo import ParallelEnv

from uavbridge.envs.episodes import Episodes
from uavbridge.envs.spaces import action_box, observation_box, state_box
from uavbridge.mission import Mission

# a timeout before a collision: under rewards.on_failure continue a step may be both
_OUTCOMES = ("success", "truncated", "collision", "out_of_bounds")


class UavParallelEnv(ParallelEnv):
    metadata = {"name": "uavbridge_v0", "render_modes": []}

    def __init__(self, mission: Mission | str = "s4", seed: int | None = None,
                 with_force: bool = False):
        self.episodes = Episodes(mission, 1, seed, with_force)
        self.mission = self.episodes.mission
        n, state_dim = self.episodes.env.num_uavs, self.episodes.env.state_dim
        self.possible_agents = [f"uav_{i}" for i in range(n)]
        self.agents: list[str] = []
        self.observation_spaces = {a: observation_box() for a in self.possible_agents}
        self.action_spaces = {a: action_box() for a in self.possible_agents}
        self.state_space = state_box(state_dim)
        self.render_mode = None
        self._act = np.zeros((1, n, 2), np.float32)

    def observation_space(self, agent: str):
        return self.observation_spaces[agent]

    def action_space(self, agent: str):
        return self.action_spaces[agent]

    def _views(self, obs: np.ndarray) -> dict[str, np.ndarray]:
        return {a: obs[0, i] for i, a in enumerate(self.possible_agents)}

    def reset(self, seed: int | None = None, options: dict | None = None):
        if seed is not None:
            self.episodes.reseed(seed)
        obs = self.episodes.reset()
        self.agents = list(self.possible_agents)
        return self._views(obs), {a: {} for a in self.agents}

    def step(self, actions: dict):
        if not self.agents:
            raise RuntimeError("step() after the episode ended: call reset()")
        for i, a in enumerate(self.possible_agents):
            self._act[0, i] = actions[a]
        obs, reward, done, info = self.episodes.step(self._act)
        over = bool(done[0])
        trunc = over and bool(info["truncated"][0])
        if over:  # the env began the next episode already; hand back the last observation
            obs = info["final_obs"]
            outcome = next(k for k in _OUTCOMES if info[k][0])
            infos = {a: {"outcome": outcome, "steps": int(info["steps"][0])} for a in self.agents}
        else:
            infos = {a: {} for a in self.agents}
        out = (self._views(obs), {a: float(reward[0, i]) for i, a in enumerate(self.possible_agents)},
               {a: over and not trunc for a in self.agents}, {a: trunc for a in self.agents}, infos)
        if over:
            self.agents = []
        return out

    def state(self) -> np.ndarray:
        """Global state (``UavEnv.state``); once the episode has ended, the next one's."""
        return self.episodes.env.state()[0]

    def close(self) -> None:
        pass
