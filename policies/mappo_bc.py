"""MAPPO initialised by behaviour cloning of the ``apf`` expert: the second baseline with
the same prior MCDDPG gets (the potential field of sim/apf.py), here as demonstrations.

1. **Behaviour cloning** (``bc_env_steps`` env-steps, counted in the budget like any
   other): the envs fly the expert's action ``apf_action(F)`` plus Gaussian noise
   ``bc_noise`` (DART, Laskey et al. 2017: the noisy expert visits the states a slightly
   wrong learner will, and every visited state is labelled with the clean expert action).
   Each vectorized step adds its UAV samples to a ring of the last ``bc_buffer`` and takes
   ``bc_updates_per_step`` Adam steps of mean-squared error of the shipped actor's mean on
   minibatches of it; cloning runs in whole rollouts (``rollout`` vectorized steps, one
   "update" each).
2. **MAPPO** (``mappo.py``, arguments and loop unchanged) from that actor, with a smaller
   initial action noise (``log_std_init`` −1.2, σ ≈ 0.30, where MAPPO starts at 0.61) so
   the first rollouts fly near the cloned policy. The value net starts untrained, so for
   the first ``bc_value_rollouts`` rollouts it learns alone (the actor is held): PPO's
   first updates on an untrained value net's advantages otherwise start undoing the
   clone at once.

The reward is the env's own: the prior enters only through the actor's starting point.
The demonstrations fly in envs of their own (seed + 1, with the field); PPO's envs run
without it. A resumed run never repeats the cloning (it lives in the saved actor); one
stopped while cloning finishes it, from an empty ring, fresh demo envs and a fresh noise
stream (not bit for bit).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
import torch

from uavbridge.errors import UserError
from uavbridge.policies import mappo
from uavbridge.sim.apf import apf_action
from uavbridge.sim.env import UavEnv
from uavbridge.sim.obs_spec import OBS_DIM


@dataclass
class Args(mappo.Args):
    """MAPPO's arguments (``mappo.Args``) and the cloning phase's."""

    log_std_init: float = -1.2
    """initial log σ of PPO's action noise after cloning (σ ≈ 0.30; MAPPO's own: −0.5)"""
    bc_env_steps: int = 200_000
    """env-steps of noisy-expert rollouts to clone from (part of the budget)"""
    bc_noise: float = 0.2
    """std of the Gaussian noise on the expert's action while collecting (DART)"""
    bc_lr: float = 1e-3
    """Adam learning rate of the cloning regression"""
    bc_batch: int = 1024
    """UAV samples per cloning step"""
    bc_buffer: int = 131_072
    """UAV samples the cloning ring holds (the most recent)"""
    bc_updates_per_step: int = 8
    """cloning Adam steps per vectorized env step (200 000 env-steps of 256 envs: 6 250)"""
    bc_value_rollouts: int = 8
    """PPO rollouts after cloning in which only the value net learns (the actor flies the
    clone): an untrained value net's advantages are noise, and PPO's first updates on them
    throw the clone away"""

    def check(self) -> None:
        if min(self.bc_env_steps, self.bc_noise, self.bc_value_rollouts) < 0 \
                or min(self.bc_batch, self.bc_buffer, self.bc_updates_per_step) < 1:
            raise UserError("--set bc_env_steps, bc_noise, bc_value_rollouts must be ≥ 0; "
                            "bc_batch, bc_buffer, bc_updates_per_step ≥ 1")
        super().check()


class ExpertCloning:
    """The ``prior`` ``mappo.train`` takes: no reward bonus, a cloning warm start."""

    worst_bonus = 0.0
    bonus = None

    def __init__(self, args: Args):
        self.args = args
        self.bc_updates = 0  # the update count when cloning ended
        self.rng = np.random.default_rng(args.seed + 1)

    def warm_start(self, policy, env, run, dev: torch.device, obs: np.ndarray,
                   state: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Clone into ``policy.mean`` while flying the noisy expert in envs of its own
        (seed + 1; PPO's ``env`` is left as it is), in chunks of ``rollout`` vectorized
        steps (each counts as one update, so the env-steps stay a multiple of MAPPO's
        rollouts) until ``bc_env_steps`` are done (a counter in the resume state: a run
        stopped while cloning goes on cloning, from a fresh ring and fresh demo envs);
        → PPO's (obs, state), unchanged."""
        a, E, c = self.args, env.num_envs, run.counters
        c.setdefault("bc_done", 0)
        if c["bc_done"] >= a.bc_env_steps:  # cloned already (a resumed run), or no cloning
            self.bc_updates = c.get("bc_updates", 0)
            return obs, state
        # its own envs, with the field (PPO's envs then run without it, a third faster)
        demo = UavEnv(env.mission, num_envs=E, seed=a.seed + 1, with_force=True)
        demo.reset()
        cap = a.bc_buffer
        x = torch.zeros(cap, OBS_DIM, device=dev)
        y = torch.zeros(cap, 2, device=dev)
        pos = size = 0
        opt = torch.optim.Adam(policy.mean.parameters(), lr=a.bc_lr)
        while c["bc_done"] < a.bc_env_steps and run.running():
            for _ in range(a.rollout):
                expert = apf_action(demo.force)
                o = torch.from_numpy(demo.obs.reshape(-1, OBS_DIM)).to(dev)
                idx = (pos + torch.arange(len(o), device=dev)) % cap
                x[idx], y[idx] = o, torch.from_numpy(expert.reshape(-1, 2)).to(dev)
                pos, size = (pos + len(o)) % cap, min(size + len(o), cap)
                noisy = expert + self.rng.normal(0.0, a.bc_noise, expert.shape)
                _, rew, done, info = demo.step(np.clip(noisy, -1.0, 1.0).astype(np.float32))
                c["episodes"] += run.stats.record(rew, done, info)
                run.advance(E)
                c["bc_done"] += E
                for _ in range(a.bc_updates_per_step):
                    b = torch.from_numpy(self.rng.integers(0, size, a.bc_batch)).to(dev)
                    loss = ((policy.mean(x[b]) - y[b]) ** 2).sum(-1).mean()
                    opt.zero_grad(set_to_none=True)
                    loss.backward()
                    opt.step()
                run.maybe_log()
            c["updates"] += 1
        self.bc_updates = c["bc_updates"] = c["updates"]
        return obs, state

    def hold_actor(self, updates: int) -> bool:
        """The first ``bc_value_rollouts`` PPO updates train the value net alone."""
        return updates < self.bc_updates + self.args.bc_value_rollouts


def train(args: Args, log=print) -> dict:
    """Train per ``args``; returns a summary dict (also what the CLI prints)."""
    return mappo.train(args, log, algo="mappo_bc", prior=ExpertCloning(args))


ARG_FIELDS = [f.name for f in fields(Args)]
