"""The learners ``uavbridge train --algo`` knows, one module each in ``policies/``.

Every module exposes the same three things, so ``train``, ``--resume`` and ``compare``
treat them alike:

* ``Args`` — a dataclass, one docstring per field; at least ``mission, seed, envs,
  minutes, env_steps, device, threads, actor_hidden, eval_every_s, eval_episodes,
  checkpoint_every_s, log_every_s, out, run_dir, resume, progress``;
* ``ARG_FIELDS`` — its field names (what ``--set FIELD=VALUE`` may change);
* ``train(args, log=print) -> dict`` — logs and selects through
  :class:`uavbridge.policies.runlog.Run`, ships a deterministic ``actor_net`` checkpoint,
  and returns ``Run.finish``'s summary.
"""

from __future__ import annotations

import importlib
from types import ModuleType

from uavbridge.errors import UserError

ALGOS: dict[str, str] = {
    "mcddpg": "MCDDPG: DDPG with an MLP critic and the potential-field critic (ours)",
    "mappo": "MAPPO: PPO, shared actor, centralized value V(o_i, s) (baseline)",
    "ippo": "IPPO: PPO, shared actor, decentralized value V(o_i) (baseline)",
    "maddpg": "MADDPG: DDPG with centralized per-agent critics (shared weights)",
    "masac": "MASAC: SAC with twin centralized per-agent critics, automatic entropy tuning",
    "isac": "ISAC: independent SAC learners (critics on own obs and action), shared weights",
    "mappo_shaped": "MAPPO, reward shaped by MCDDPG's Critic2 term (baseline, same prior)",
    "mappo_bc": "MAPPO from behaviour cloning of the apf expert (baseline, same prior)",
}


def algo_module(name: str) -> ModuleType:
    if name not in ALGOS:
        raise UserError(f"--algo {name}: unknown (choose from {', '.join(ALGOS)})")
    return importlib.import_module(f"uavbridge.policies.{name}")
