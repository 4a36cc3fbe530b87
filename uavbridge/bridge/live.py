"""``fly --live [PORT]``: the flight's channels, live, over the Foxglove WebSocket protocol
(``foxglove-sdk``'s server; open ``ws://127.0.0.1:8765`` in Foxglove).

The same messages the MCAP log carries, on the same topics and JSON schemas:
``/vehicle/<sysid>/fix`` and ``/target/<j>/fix`` (``foxglove.LocationFix``), ``/scene``
(``foxglove.SceneUpdate``), ``/bridge/step`` (world, observations, actions, setpoints),
``/bridge/critic`` (APF force, Critic2 value), ``/bridge/meta`` and ``/bridge/report``. Raw
MAVLink frames stay in the file only.

A slow or stalled client never slows the control loop (``uavbridge/live.py``).
"""

from __future__ import annotations

import json
import time

from uavbridge.bridge.mcaplog import ANY, LOCATION_FIX, SCENE_UPDATE, FlightLog
from uavbridge.live import LiveServer

LIVE_PREFIXES = ("/vehicle/", "/target/", "/scene", "/bridge/")


class LiveLog(FlightLog):
    """A flight log that also serves its channels live; ``inner`` (a FlightLog or None)
    still gets everything. Reuses FlightLog's message building (fixes, scene) through
    :meth:`write`, the one place a message leaves."""

    def __init__(self, server: LiveServer, inner: FlightLog | None = None, mission=None):
        """``mission``: advertise its channels now (clients see them from the start)."""
        self.server, self.inner = server, inner
        if mission is not None:
            topics = ([(f"/vehicle/{i + 1}/fix", LOCATION_FIX) for i in range(mission.uav.count)]
                      + [(f"/target/{j}/fix", LOCATION_FIX) for j in range(mission.targets.count)]
                      + [("/scene", SCENE_UPDATE)] + [(f"/bridge/{t}", ANY) for t in (
                          "meta", "step", "critic", "report")])
            for topic, schema in topics:
                server.json_channel(topic, schema)
        self.t0_wall = inner.t0_wall if inner else time.monotonic()
        self.unix0 = inner.unix0 if inner else time.time()
        self.closed = False

    @property
    def pending(self) -> list:  # MAVLink frames waiting to be encoded: the file's business
        return self.inner.pending if self.inner else []

    def write(self, topic: str, obj: dict, wall: float | None = None, schema: dict = ANY) -> None:
        wall = time.monotonic() if wall is None else wall
        if self.inner is not None:
            self.inner.write(topic, obj, wall, schema)
        if topic.startswith(LIVE_PREFIXES):
            self.server.publish(topic, schema, json.dumps(obj, separators=(",", ":")).encode(),
                                self._unix(wall))

    def metadata(self, name: str, values: dict) -> None:
        if self.inner is not None:
            self.inner.metadata(name, values)

    def mavlink(self, direction: str, i: int, msg, raw: bytes, wall: float) -> None:
        if self.inner is not None:
            self.inner.mavlink(direction, i, msg, raw, wall)

    def drain(self, max_items: int | None = None) -> None:
        if self.inner is not None:
            self.inner.drain(max_items)

    def maybe_flush(self, force: bool = False) -> None:
        if self.inner is not None:
            self.inner.maybe_flush(force)

    def close(self) -> None:
        if not self.closed and self.inner is not None:
            self.inner.close()
        self.closed = True
