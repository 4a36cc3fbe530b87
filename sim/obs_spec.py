"""The observation layout: one definition, read by the env kernel, the bridge and checkpoints.

Each UAV sees a fixed-size float32 vector (the same size in every mission, so one policy
can fly 3, 6 or 9 vehicles). World frame, x east, y north. Lengths are divided by the
mission's half-extent ``L``, velocities by the UAV ``max_speed``. Entity slots are sorted
nearest first; an absent entity (fewer in the mission, lost from telemetry, or too stale:
older than ``MAX_AGE_S``) has ``present = 0`` and every other field of its slot 0.

Bump ``OBS_VERSION`` on any change: checkpoints store it and refuse a mismatch.
"""

from __future__ import annotations

from dataclasses import dataclass

OBS_VERSION = 1
K_TARGETS = 3
"""Target slots: the nearest 3 targets."""
K_UAVS = 4
"""Neighbour slots: the nearest 4 other UAVs."""
K_OBSTACLES = 4
"""Obstacle slots: the nearest 4 obstacles (by surface distance)."""
MAX_AGE_S = 2.0
"""The bridge masks any entity whose telemetry is older than this (vehicle clock)."""


@dataclass(frozen=True)
class Field:
    name: str
    doc: str


OWN = (
    Field("x", "position x relative to the world centre / L"),
    Field("y", "position y relative to the world centre / L"),
    Field("cos_psi", "cos of heading"),
    Field("sin_psi", "sin of heading"),
    Field("speed", "airspeed / uav.max_speed"),
    Field("wall_xmin", "distance to the west bound / L"),
    Field("wall_xmax", "distance to the east bound / L"),
    Field("wall_ymin", "distance to the south bound / L"),
    Field("wall_ymax", "distance to the north bound / L"),
)
TASK = (
    Field("ring_inner", "task.ring.inner / L"),
    Field("ring_outer", "task.ring.outer / L"),
    Field("inv_k", "1 / task.uavs_per_target"),
    Field("hold", "steps the formation has held / task.hold_steps"),
)
TARGET = (
    Field("present", "1 if this slot holds a target"),
    Field("dx", "target x − own x, / L"),
    Field("dy", "target y − own y, / L"),
    Field("dist", "centre distance / L"),
    Field("vx", "target velocity x / uav.max_speed"),
    Field("vy", "target velocity y / uav.max_speed"),
    Field("rank", "how many other UAVs are nearer this target, / uav.count"),
    Field("fill", "UAVs in this target's ring (nearest to it), / task.uavs_per_target"),
)
UAV = (
    Field("present", "1 if this slot holds a UAV"),
    Field("dx", "neighbour x − own x, / L"),
    Field("dy", "neighbour y − own y, / L"),
    Field("dist", "centre distance / L"),
    Field("dvx", "neighbour velocity x − own, / uav.max_speed"),
    Field("dvy", "neighbour velocity y − own, / uav.max_speed"),
)
OBSTACLE = (
    Field("present", "1 if this slot holds an obstacle"),
    Field("dx", "obstacle centre x − own x, / L"),
    Field("dy", "obstacle centre y − own y, / L"),
    Field("gap", "distance between surfaces (negative = collision) / L"),
    Field("radius", "obstacle radius / L"),
)

OWN_OFF = 0
TASK_OFF = OWN_OFF + len(OWN)
TGT_OFF = TASK_OFF + len(TASK)
TGT_W = len(TARGET)
UAV_OFF = TGT_OFF + K_TARGETS * TGT_W
UAV_W = len(UAV)
OBS_OFF = UAV_OFF + K_UAVS * UAV_W
OBS_W = len(OBSTACLE)
OBS_DIM = OBS_OFF + K_OBSTACLES * OBS_W


def field_names() -> list[str]:
    """Flat names, index = position in the vector: ``own.x`` … ``obstacle3.radius``."""
    names = [f"own.{f.name}" for f in OWN] + [f"task.{f.name}" for f in TASK]
    for group, fields, k in (("target", TARGET, K_TARGETS), ("uav", UAV, K_UAVS),
                             ("obstacle", OBSTACLE, K_OBSTACLES)):
        names += [f"{group}{i}.{f.name}" for i in range(k) for f in fields]
    assert len(names) == OBS_DIM
    return names


def spec_dict() -> dict:
    """What a checkpoint records about the observation it was trained on."""
    return {"version": OBS_VERSION, "dim": OBS_DIM, "fields": field_names()}
