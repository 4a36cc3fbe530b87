"""Compile (and cache) every env kernel: ``python -m uavbridge.sim.warmup``."""

from __future__ import annotations

import numpy as np

from uavbridge.sim.env import UavEnv
from uavbridge.sim.kernels import PARALLEL_MIN_ENVS


def main() -> None:
    for n in (1, PARALLEL_MIN_ENVS):
        env = UavEnv("s3", num_envs=n)
        env.step(np.zeros((n, env.num_uavs, 2), np.float32))
    # the bridge calls the per-world kernels from Python (compiled on their own)
    from uavbridge.bridge.worldview import WorldView
    wv = WorldView(env.mission)
    wv.geometry()
    wv.check()
    wv.observe(0)


if __name__ == "__main__":
    main()
