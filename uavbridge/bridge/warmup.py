"""Compile (and cache) the env kernels the bridge calls from Python, on one world rebuilt
from telemetry: ``python -m uavbridge.bridge.warmup`` (after ``uavbridge.sim.warmup``).
Compiled on first use otherwise, which delays a first flight's start."""

from __future__ import annotations


def main() -> None:
    import numpy as np
    from uavbridge.bridge.worldview import WorldView
    from uavbridge.mission import load_mission
    from uavbridge.sim.outcome import episode_outcome
    wv = WorldView(load_mission("s3"))
    wv.geometry()
    wv.check()
    wv.observe(0)
    wv.shield(np.zeros((wv.N, 2)), np.zeros(wv.N))
    episode_outcome(0, 1, False, False, 0, 1)


if __name__ == "__main__":
    main()
