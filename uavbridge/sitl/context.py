"""What the SITL's message and command handlers may touch: the vehicles, their state and
mission protocols, the clock and telemetry schedule, the send functions, and the two
SITL-only controls. The server builds one; handlers never see the server itself."""

from __future__ import annotations

from collections import Counter, deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from uavbridge.mavlink.geo import Geo
from uavbridge.mavlink.modes import Profile
from uavbridge.sitl.autopilot import Autopilot
from uavbridge.sitl.clock import SimClock
from uavbridge.sitl.mission_proto import MissionProtocol
from uavbridge.sitl.telemetry import Scheduler
from uavbridge.sitl.transport import UdpEndpoint


class SitlControl(Protocol):
    """The SITL-only commands (docs/sitl.md): scenario reset and lockstep; a parameter write
    that changes the simulation."""

    def reset_episode(self, episode: int, of: int, seed: int | None = None) -> None: ...
    def flies_env_step(self) -> bool: ...
    def lockstep_grant(self, until_ms: int) -> int: ...
    def lockstep_off(self, why: str) -> None: ...
    def param_changed(self, i: int, name: str, value: float) -> None: ...


@dataclass
class HandlerContext:
    n: int
    aps: list[Autopilot]                 # one per vehicle, index = sysid - 1
    states: np.ndarray                   # [n, state] the vehicles' env states (live)
    missions: list[MissionProtocol]
    endpoints: list[UdpEndpoint]         # filled when the sockets open
    profile: Profile
    geo: Geo
    clock: SimClock
    sched: Scheduler
    counters: Counter
    param_queue: deque                   # PARAM_REQUEST_LIST jobs [i, next index, addr]
    pending_oneshot: list                # (i, msgid, addr) sent with this tick's telemetry
    reply: Callable[[int, Any, tuple], None]
    broadcast: Callable[[int, Any], None]
    build: Callable[[int, int], Any]     # (msgid, i) → that vehicle's message now
    control: SitlControl
