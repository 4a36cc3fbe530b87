"""``fly --live [PORT]``: the flight's channels, live, over the Foxglove WebSocket protocol
(``foxglove-sdk``'s server; open ``ws://127.0.0.1:8765`` in Foxglove).

The same messages the MCAP log carries, on the same topics and JSON schemas:
``/vehicle/<sysid>/fix`` and ``/target/<j>/fix`` (``foxglove.LocationFix``), ``/scene``
(``foxglove.SceneUpdate``), ``/bridge/step`` (world, observations, actions, setpoints),
``/bridge/critic`` (APF force, Critic2 value), ``/bridge/meta`` and ``/bridge/report``. Raw
MAVLink frames stay in the file only.

A slow or stalled client never slows the control loop: ``Channel.log`` hands the message to
the SDK's server, which queues at most ``BACKLOG`` messages per client and drops the oldest
past that (its sending runs on its own threads, off the GIL).
"""

from __future__ import annotations

import json
import time

from uavbridge.bridge.mcaplog import ANY, FlightLog
from uavbridge.errors import UserError

DEFAULT_PORT = 8765
BACKLOG = 1024
"""Messages queued per client before the oldest are dropped (about 10 s of a 9-UAV flight)."""
LIVE_PREFIXES = ("/vehicle/", "/target/", "/scene", "/bridge/")


class LiveServer:
    """A Foxglove WebSocket server on ``host:port`` (port 0: any free one, see ``port``)."""

    def __init__(self, port: int = DEFAULT_PORT, host: str = "127.0.0.1"):
        try:
            import foxglove
        except ImportError:
            raise UserError("--live needs foxglove-sdk (pip install 'uavbridge[live]')") from None
        if not 0 <= port <= 65535:
            raise UserError(f"--live port must be in 0…65535, got {port}")
        self._foxglove = foxglove
        foxglove.set_log_level("ERROR")  # its per-client notices are not the flight's output
        self.context = foxglove.Context()  # channels of this flight only, not the global log
        try:
            self.server = foxglove.start_server(name="uavbridge", host=host, port=port,
                                                context=self.context,
                                                message_backlog_size=BACKLOG)
        except Exception as e:  # the SDK reports a taken port as a RuntimeError of its own
            raise UserError(f"--live {host}:{port}: cannot serve ({str(e).strip()[:120]})"
                            ) from None
        self.host, self.port = host, self.server.port
        self._channels: dict[str, object] = {}

    def publish(self, topic: str, schema: dict, data: bytes, log_time_ns: int) -> None:
        ch = self._channels.get(topic)
        if ch is None:
            name = schema.get("title", "uavbridge." + topic.strip("/").split("/")[-1])
            ch = self._channels[topic] = self._foxglove.Channel(
                topic, message_encoding="json", context=self.context,
                schema=self._foxglove.Schema(name=name, encoding="jsonschema",
                                             data=json.dumps(schema).encode()))
        ch.log(data, log_time=log_time_ns)

    def close(self) -> None:
        self.server.stop()


class LiveLog(FlightLog):
    """A flight log that also serves its channels live; ``inner`` (a FlightLog or None)
    still gets everything. Reuses FlightLog's message building (fixes, scene) through
    :meth:`write`, the one place a message leaves."""

    def __init__(self, server: LiveServer, inner: FlightLog | None = None):  # noqa: D107
        self.server, self.inner = server, inner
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
