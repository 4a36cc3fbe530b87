"""The Foxglove WebSocket server ``fly --live`` and ``sitl --live`` serve on
(``foxglove-sdk``'s, not a hand-written one; loopback unless told otherwise).

Publishing never waits for a client: ``Channel.log`` hands the message to the SDK's server,
which queues at most :data:`BACKLOG` messages per client and drops the oldest past that,
sending on its own threads (off the GIL) — a slow, stalled or vanished client costs the
caller nothing.
"""

from __future__ import annotations

import json

from uavbridge.errors import UserError

DEFAULT_PORT = 8765
BACKLOG = 1024
"""Messages queued per client before the oldest are dropped (about 10 s of a 9-UAV flight)."""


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

    def json_channel(self, topic: str, schema: dict):
        """The JSON channel of ``topic``, made (and advertised) the first time. Made up front
        where the topics are known: a client that subscribes to a channel in the instant it
        is advertised can be told it is unknown (seen with foxglove-sdk 0.30)."""
        ch = self._channels.get(topic)
        if ch is None:
            name = schema.get("title", "uavbridge." + topic.strip("/").split("/")[-1])
            ch = self._channels[topic] = self._foxglove.Channel(
                topic, message_encoding="json", context=self.context,
                schema=self._foxglove.Schema(name=name, encoding="jsonschema",
                                             data=json.dumps(schema).encode()))
        return ch

    def publish(self, topic: str, schema: dict, data: bytes, log_time_ns: int) -> None:
        self.json_channel(topic, schema).log(data, log_time=log_time_ns)

    def close(self) -> None:
        self.server.stop()

    def channel(self, topic: str, factory=None):
        """The SDK channel of ``topic`` (made by ``factory(topic, context)`` the first time)."""
        ch = self._channels.get(topic)
        if ch is None:
            ch = self._channels[topic] = factory(topic, self.context)
        return ch
