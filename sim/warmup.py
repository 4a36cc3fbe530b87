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
    # the SITL's own kernels (guided env-step response, derived telemetry): compiled on
    # first use otherwise, which delays a fresh `uavbridge sitl`'s start and its Ctrl-C
    from uavbridge.sitl import telemetry as tm
    from uavbridge.sitl.options import SitlOptions
    from uavbridge.sitl.server import Sitl
    sitl = Sitl(SitlOptions(n=2, mission="s3"))  # no sockets until open()
    if sitl.response is not None:
        sitl.response.mask[:] = True
        sitl.response.before(sitl.states, sitl.setpoints)
        sitl.response.after(sitl.states)
    from uavbridge.sim.inner_loops import warm
    warm()  # the JSBSim airframe's inner loops (which need no jsbsim to compile)
    g = sitl.geo
    tm.compute_derived(sitl.states, sitl.prev_alt, sitl.dt, g.lat0, g.lon0, g._m_per_deg_lat,
                       g._m_per_deg_lon, sitl.mpu, sitl.D)


if __name__ == "__main__":
    main()
