"""Seeded Gaussian draws for the realistic vehicle, counter-based like every env draw:
a value is a hash of (key, counter), so a vehicle's gusts and sensor noise replay exactly
from the seed whatever the batch size or the order vehicles are stepped in."""

from __future__ import annotations

import math

import numpy as np

from uavbridge.sim.jit import jit
from uavbridge.sim.rng import _mix, uniform

STREAM_PARAMS, STREAM_WIND, STREAM_SENSORS = 1, 2, 3


@jit(inline="always")
def gauss(key, counter):
    """Standard normal (Box–Muller) from the counter pair ``2·counter``, ``2·counter + 1``."""
    u1 = 1.0 - uniform(key, 2 * counter, 0.0, 1.0)  # (0, 1]: log stays finite
    u2 = uniform(key, 2 * counter + 1, 0.0, 1.0)
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)


@jit
def stream_key(world_key, vehicle, stream):
    """The key of one vehicle's noise stream within a world (episode)."""
    return _mix(_mix(world_key ^ np.uint64(vehicle)) ^ np.uint64(stream << 56))
