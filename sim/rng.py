"""Counter-based randomness of the env: every draw is a hash of (seed, env index, episode
number, draw counter), so env ``e`` replays identically at any batch size and after any
partial reset of other envs. The SITL's scenario reset draws the same keys.
"""

from __future__ import annotations

import numpy as np
from uavbridge.sim.jit import jit


@jit(inline="always")
def _mix(x):
    x = x + np.uint64(0x9E3779B97F4A7C15)
    x = (x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    x = (x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return x ^ (x >> np.uint64(31))


@jit(inline="always")
def episode_key(seed, e, ep):
    return _mix(_mix(_mix(np.uint64(seed)) ^ np.uint64(e)) ^ np.uint64(ep))


@jit(inline="always")
def uniform(key, counter, lo, hi):
    u = (_mix(key ^ _mix(np.uint64(counter))) >> np.uint64(11)) * (1.0 / 9007199254740992.0)
    return lo + (hi - lo) * u
