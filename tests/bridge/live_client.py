"""A Foxglove WebSocket client for the live-view tests: subscribes to topics and decodes
the messages (the protocol's binary MessageData frames)."""

from __future__ import annotations

import json
import struct
import threading
import time

from websockets.sync.client import connect

SUBPROTOCOL = "foxglove.sdk.v1"
MESSAGE_DATA = 0x01


class LiveClient(threading.Thread):
    """Subscribes to every advertised channel whose topic passes ``want``; with
    ``stall_after`` set, stops reading once subscribed to that many (its socket then backs
    up: a stalled client). ``messages``: topic → list of decoded JSON (raw bytes for other
encodings). Bounded by ``timeout``."""

    def __init__(self, port: int, want=lambda t: True, stall_after: int | None = None,
                 timeout: float = 60.0):
        super().__init__(daemon=True)
        self.port, self.want, self.stall_after, self.timeout = port, want, stall_after, timeout
        self.messages: dict[str, list] = {}
        self.subscribed: dict[int, str] = {}
        self.encoding: dict[int, str] = {}
        self.ready = threading.Event()  # connected: the server sent its serverInfo
        self.stalled = threading.Event()
        self.stop = threading.Event()
        self.error: Exception | None = None

    def run(self) -> None:
        deadline = time.monotonic() + self.timeout
        try:
            with connect(f"ws://127.0.0.1:{self.port}", subprotocols=[SUBPROTOCOL],
                         max_queue=1, open_timeout=10, close_timeout=2) as ws:  # stopped reading: the close reply may sit behind unread data
                while not self.stop.is_set() and time.monotonic() < deadline:
                    if self.stall_after is not None and len(self.subscribed) >= self.stall_after:
                        self.stalled.set()  # read nothing more: the server's queue fills
                        self.stop.wait(deadline - time.monotonic())
                        return
                    try:
                        frame = ws.recv(timeout=0.5)
                    except TimeoutError:
                        continue
                    if isinstance(frame, str):
                        self._control(ws, json.loads(frame))
                    elif frame[0] == MESSAGE_DATA:
                        sub, _ = struct.unpack_from("<IQ", frame, 1)
                        topic = self.subscribed.get(sub)
                        if topic is not None:
                            body = frame[13:]
                            self.messages.setdefault(topic, []).append(
                                json.loads(body) if self.encoding[sub] == "json" else body)
        except Exception as e:  # reported to the test, which fails on it
            self.error = e

    def _control(self, ws, msg: dict) -> None:
        if msg.get("op") == "serverInfo":
            self.ready.set()
        if msg.get("op") != "advertise":
            return
        subs = []
        for ch in msg["channels"]:
            if self.want(ch["topic"]) and ch["id"] not in self.subscribed:
                self.subscribed[ch["id"]] = ch["topic"]
                self.encoding[ch["id"]] = ch["encoding"]
                subs.append({"id": ch["id"], "channelId": ch["id"]})
        if subs:
            ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))


def protobuf_doubles(body: bytes) -> dict[int, float]:
    """The top-level ``double`` fields of a protobuf message, by field number (enough to
    read a foxglove.LocationFix: latitude 1, longitude 2, altitude 3)."""
    out, i = {}, 0

    def varint() -> int:
        nonlocal i
        v = shift = 0
        while True:
            b = body[i]
            i += 1
            v |= (b & 0x7F) << shift
            shift += 7
            if not b & 0x80:
                return v
    while i < len(body):
        key = varint()
        field, wire = key >> 3, key & 7
        if wire == 0:
            varint()
        elif wire == 1:
            out[field] = struct.unpack_from("<d", body, i)[0]
            i += 8
        elif wire == 2:
            n = varint()  # (not `i += varint()`: that reads i before varint moves it)
            i += n
        elif wire == 5:
            i += 4
        else:
            raise ValueError(f"protobuf wire type {wire}")
    return out
