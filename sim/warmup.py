"""Compile (and cache) every env kernel: ``python -m uavbridge.sim.warmup``.

The SITL and the bridge warm the kernels they call themselves: ``python -m
uavbridge.sitl.warmup`` and ``python -m uavbridge.bridge.warmup``.
"""

from __future__ import annotations

import numpy as np

from uavbridge.sim.env import UavEnv
from uavbridge.sim.kernels import PARALLEL_MIN_ENVS


def main() -> None:
    for n in (1, PARALLEL_MIN_ENVS):
        env = UavEnv("s3", num_envs=n)
        env.step(np.zeros((n, env.num_uavs, 2), np.float32))
    from uavbridge.sim.inner_loops import warm
    warm()  # the JSBSim airframe's inner loops (which need no jsbsim to compile)


if __name__ == "__main__":
    main()
