"""How an episode step ends: the env's kernel and the bridge's control loop both ask here.

Compiled with the project's ``@jit`` so the env step inlines it; plain Python calls it too.
"""

from __future__ import annotations

from uavbridge.sim.jit import jit

RUNNING, SUCCESS, COLLISION, OUT_OF_BOUNDS, TIMEOUT = 0, 1, 2, 3, 4
OUTCOME_NAMES = (None, "success", "collision", "out_of_bounds", "timeout")


@jit(inline="always")
def episode_outcome(hold, hold_steps, collision, outside, steps, max_steps):
    """After step ``steps``: success once the formation has held ``hold_steps`` steps with
    no collision and nobody out of bounds; else a collision, else out of bounds, else a
    timeout at ``max_steps``; else RUNNING."""
    if hold >= hold_steps and not collision and not outside:
        return SUCCESS
    if collision:
        return COLLISION
    if outside:
        return OUT_OF_BOUNDS
    if steps >= max_steps:
        return TIMEOUT
    return RUNNING
