"""The episode bookkeeping the three interfaces share: which worlds hold an episode that has
begun but not been stepped, so a ``reset`` takes that one instead of discarding it.

``UavEnv`` starts each world's first episode when it is built and the next one inside the
step that ends the last; serving resets from those keeps every interface on the env's own
episode sequence (world ``e``'s ``r``-th episode is ``kernels.episode_key(seed, e, r)``, the
set ``eval`` and the SITL's scenario reset draw) and wastes no step.
"""

from __future__ import annotations

import numpy as np

from uavbridge.mission import Mission, load_mission
from uavbridge.sim.env import UavEnv


class Episodes:
    def __init__(self, mission: Mission | str, num_envs: int, seed: int | None, with_force: bool):
        self.mission = load_mission(mission) if isinstance(mission, str) else mission
        self.num_envs, self.with_force = num_envs, with_force
        self.reseed(seed)

    def reseed(self, seed: int | None) -> None:
        """A new episode stream: the env's worlds derive from its seed."""
        self.env = UavEnv(self.mission, num_envs=self.num_envs, seed=seed,
                          with_force=self.with_force)
        self.fresh = np.ones(self.num_envs, bool)

    def reset(self, mask: np.ndarray | None = None) -> np.ndarray:
        """Observation [E, N, O] after starting episodes where ``mask`` (all if None)."""
        want = np.ones(self.num_envs, bool) if mask is None else np.asarray(mask, bool)
        need = want & ~self.fresh
        obs = self.env.reset(need) if need.any() else self.env.obs
        self.fresh |= want
        return obs

    def step(self, actions: np.ndarray):
        obs, reward, done, info = self.env.step(actions)
        np.copyto(self.fresh, done)
        return obs, reward, done, info
