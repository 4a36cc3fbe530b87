"""The version of the env's physics, recorded in every policy checkpoint.

Bump :data:`DYNAMICS_VERSION` whenever a change to the env makes the same actions lead to
different states or outcomes (vehicle model, target motion, spawning, collision or success
rules, the step): a checkpoint trained on other dynamics is then refused at load time. The
mission hash covers only the YAML, not this code.
"""

DYNAMICS_VERSION = 1
