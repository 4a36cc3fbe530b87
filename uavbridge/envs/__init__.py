"""Standard RL interfaces over :class:`uavbridge.sim.env.UavEnv`, one module each, each an
optional extra (``docs/envs.md``):

- :mod:`uavbridge.envs.parallel_env` — PettingZoo ``ParallelEnv`` (``pip install uavbridge[pettingzoo]``);
- :mod:`uavbridge.envs.vector_env` — Gymnasium ``VectorEnv`` of whole fleets (``[gymnasium]``);
- :mod:`uavbridge.envs.torchrl_env` — TorchRL ``EnvBase``, ``("agents", …)`` grouping (``[torchrl]``).

Nothing here is imported by the rest of uavbridge, so none of these libraries is needed
to train with the built-in learners or to fly.
"""
