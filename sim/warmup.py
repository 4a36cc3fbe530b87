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
    # the realistic vehicle (guidance, airframe, wind, sensors)
    from uavbridge.sim.fleet import RealisticFleet
    fleet = RealisticFleet(env.mission, 2)
    fleet.reset(np.zeros((2, 6)) + [0.0, 0.0, 60.0, 0.0, 0.05, 0.0])
    fleet.step(np.zeros((2, 3)) + [0.0, 0.05, 60.0])
    fleet.law[:] = 1
    fleet.step(np.zeros((2, 3)) + [0.0, 0.05, 60.0])
    fleet.set_param(0, fleet.Q[0, 0])
    from uavbridge.sim.inner_loops import warm
    warm()  # the JSBSim airframe's inner loops (which need no jsbsim to compile)


if __name__ == "__main__":
    main()
