"""Gymnasium spaces of the env, shared by the PettingZoo and Gymnasium interfaces."""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

from uavbridge.sim.obs_spec import OBS_DIM
from uavbridge.sim.vehicle import ACTION_DIM


def observation_box(*lead: int) -> spaces.Box:
    """One UAV's observation (``sim/obs_spec.py``), or ``lead``-shaped stacks of them. The
    fields are normalized but not clipped (a position past the bound reads > 1), so the box
    is unbounded."""
    return spaces.Box(-np.inf, np.inf, (*lead, OBS_DIM), np.float32)


def action_box(*lead: int) -> spaces.Box:
    """One UAV's action: a velocity command in [-1, 1]² (``sim/vehicle.py``)."""
    return spaces.Box(-1.0, 1.0, (*lead, ACTION_DIM), np.float32)


def state_box(state_dim: int) -> spaces.Box:
    """The global state ``UavEnv.state()`` of one world."""
    return spaces.Box(-np.inf, np.inf, (state_dim,), np.float32)
