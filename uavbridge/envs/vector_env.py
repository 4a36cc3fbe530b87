"""Gymnasium ``VectorEnv`` over :class:`~uavbridge.sim.env.UavEnv`: ``num_envs`` worlds,
each sub-env a whole fleet (observation ``[N, OBS_DIM]``, action ``[N, 2]``).

    envs = UavVectorEnv("s4", num_envs=64, seed=0)
    obs, info = envs.reset()                               # [64, N, OBS_DIM]
    obs, rew, term, trunc, info = envs.step(envs.action_space.sample())

Autoreset follows ``gymnasium.vector.AutoresetMode.SAME_STEP`` (the env's own): a sub-env
that ends returns the first observation of its next episode, and its last one is in
``info["final_obs"]`` where ``info["_final_obs"]`` is true. The reward is the fleet's (the
sum over UAVs); the per-UAV rewards are ``info["agent_reward"]`` [E, N]. Observations are
the env's buffers (no copy), valid until the step after next, as ``UavEnv``'s are.
"""

from __future__ import annotations

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from uavbridge.envs.episodes import Episodes
from uavbridge.envs.spaces import action_box, observation_box
from uavbridge.mission import Mission


class UavVectorEnv(VectorEnv):
    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}

    def __init__(self, mission: Mission | str = "s4", num_envs: int = 1, seed: int | None = None,
                 with_force: bool = False):
        self.episodes = Episodes(mission, num_envs, seed, with_force)
        self.mission, self.num_envs = self.episodes.mission, num_envs
        n = self.episodes.env.num_uavs
        self.single_observation_space = observation_box(n)
        self.single_action_space = action_box(n)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.render_mode = None

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """``options={"reset_mask": bool[E]}`` resets only those sub-envs."""
        if seed is not None:
            self.episodes.reseed(seed)
        return self.episodes.reset((options or {}).get("reset_mask")), {}

    def step(self, actions):
        obs, reward, done, info = self.episodes.step(actions)
        trunc = done & info["truncated"]
        out = {"success": info["success"], "collision": info["collision"],
               "out_of_bounds": info["out_of_bounds"], "steps": info["steps"],
               "agent_reward": reward, "final_obs": info["final_obs"], "_final_obs": done}
        if self.episodes.with_force:
            out["force"] = info["force"]
        return obs, reward.sum(1), done & ~trunc, trunc, out

    def state(self) -> np.ndarray:
        """Global state [E, state_dim] (``UavEnv.state``)."""
        return self.episodes.env.state()
