"""Helpers of the bridge tests (a module name of its own: ``conftest`` is ambiguous when
several test folders are collected together)."""

from __future__ import annotations

from uavbridge.bridge.controller import Flight, FlyOptions
from uavbridge.bridge.policy import make_policy
from uavbridge.mission import load_mission


def fly(connect: str, mission: str = "s3", policy: str = "apf", log=None, **kw) -> dict:
    m = load_mission(mission)
    act, label = make_policy(policy, m)
    opt = FlyOptions(connect=connect, **kw)
    return Flight(m, act, label, opt, log=log).run()
