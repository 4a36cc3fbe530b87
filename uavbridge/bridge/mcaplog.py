"""The flight log: MCAP, JSON messages, Foxglove well-known schemas where they fit.

Channels: ``/mavlink/in`` and ``/mavlink/out`` (every frame: raw bytes base64 + decoded
fields), ``/bridge/step`` (per decision: world, observations, actions, setpoints, ages,
latency), ``/bridge/meta`` (mission, obstacles — once), ``/bridge/report`` (at the end),
``/bridge/critic`` (per decision: APF force, Critic2 value ``q_F`` of the action sent),
``/vehicle/<sysid>/fix`` and ``/target/<j>/fix`` (``foxglove.LocationFix``) and ``/scene``
(``foxglove.SceneUpdate``: UAVs, targets, rings, obstacles in the local ``map`` frame, m).

The writer closes a chunk (and flushes the file) at least every ``flush_s`` wall seconds,
so a SIGKILL loses at most that much; :func:`read` reads such a truncated file back.
"""

from __future__ import annotations

import base64
import json
import math
import time

from mcap.writer import CompressionType, Writer

_TIME = {"type": "object", "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}}}
_VEC3 = {"type": "object", "properties": {k: {"type": "number"} for k in "xyz"}}
_QUAT = {"type": "object", "properties": {k: {"type": "number"} for k in "xyzw"}}
_POSE = {"type": "object", "properties": {"position": _VEC3, "orientation": _QUAT}}
_COLOR = {"type": "object", "properties": {k: {"type": "number"} for k in "rgba"}}
LOCATION_FIX = {
    "title": "foxglove.LocationFix", "type": "object",
    "properties": {"timestamp": _TIME, "frame_id": {"type": "string"},
                   "latitude": {"type": "number"}, "longitude": {"type": "number"},
                   "altitude": {"type": "number"},
                   "position_covariance": {"type": "array", "items": {"type": "number"}},
                   "position_covariance_type": {"type": "integer"}}}
_PRIM = {"type": "object", "properties": {"pose": _POSE, "size": _VEC3, "color": _COLOR}}
_CYL = {"type": "object", "properties": {"pose": _POSE, "size": _VEC3, "bottom_scale": {"type": "number"},
                                          "top_scale": {"type": "number"}, "color": _COLOR}}
_ENTITY = {"type": "object", "properties": {
    "timestamp": _TIME, "frame_id": {"type": "string"}, "id": {"type": "string"},
    "lifetime": _TIME, "frame_locked": {"type": "boolean"},
    "metadata": {"type": "array", "items": {"type": "object"}},
    "arrows": {"type": "array", "items": _PRIM}, "cubes": {"type": "array", "items": _PRIM},
    "spheres": {"type": "array", "items": _PRIM}, "cylinders": {"type": "array", "items": _CYL},
    "lines": {"type": "array", "items": {"type": "object"}},
    "triangles": {"type": "array", "items": {"type": "object"}},
    "texts": {"type": "array", "items": {"type": "object"}},
    "models": {"type": "array", "items": {"type": "object"}}}}
SCENE_UPDATE = {"title": "foxglove.SceneUpdate", "type": "object", "properties": {
    "deletions": {"type": "array", "items": {"type": "object"}},
    "entities": {"type": "array", "items": _ENTITY}}}
ANY = {"type": "object"}


def _ts(t: float) -> dict:
    s = int(t)
    return {"sec": s, "nsec": int((t - s) * 1e9)}


def _clean(v):
    if isinstance(v, (bytes, bytearray)):
        try:
            return v.decode("ascii").rstrip("\x00")
        except UnicodeDecodeError:
            return base64.b64encode(bytes(v)).decode()
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, (list, tuple)):
        return [_clean(x) for x in v]
    return v


class FlightLog:
    def __init__(self, path: str, flush_s: float = 0.5) -> None:
        try:
            self.f = open(path, "wb")
        except OSError as e:
            from uavbridge.errors import UserError
            raise UserError(f"{path}: cannot write the flight log: {e.strerror}") from None
        self.w = Writer(self.f, chunk_size=1 << 22, compression=CompressionType.ZSTD)
        self.w.start(profile="", library="uavbridge bridge")
        self.flush_s = flush_s
        self._last_flush = time.monotonic()
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self.pending: list = []     # (direction, vehicle, msg, raw, wall): encoded off the hot path
        self.t0_wall = time.monotonic()
        self.unix0 = time.time()
        self.closed = False

    def _chan(self, topic: str, schema: dict) -> int:
        c = self._channels.get(topic)
        if c is None:
            name = schema.get("title", "uavbridge." + topic.strip("/").split("/")[-1])
            sid = self._schemas.get(name)
            if sid is None:
                sid = self.w.register_schema(name, "jsonschema", json.dumps(schema).encode())
                self._schemas[name] = sid
            c = self._channels[topic] = self.w.register_channel(topic, "json", sid)
        return c

    def _unix(self, wall: float) -> int:
        return int((self.unix0 + wall - self.t0_wall) * 1e9)

    def write(self, topic: str, obj: dict, wall: float | None = None, schema: dict = ANY) -> None:
        wall = time.monotonic() if wall is None else wall
        t = self._unix(wall)
        self.w.add_message(self._chan(topic, schema), log_time=t, publish_time=t,
                           data=json.dumps(obj, separators=(",", ":")).encode())

    def metadata(self, name: str, values: dict) -> None:
        """An MCAP metadata record (string → string; other values as JSON)."""
        self.w.add_metadata(name, {k: v if isinstance(v, str) else json.dumps(_clean(v))
                                   for k, v in values.items()})

    def mavlink(self, direction: str, i: int, msg, raw: bytes, wall: float) -> None:
        self.pending.append((direction, i, msg, raw, wall))

    def drain(self, max_items: int | None = None) -> None:
        """Encode queued MAVLink frames (call when the control loop is idle; ``max_items``
        bounds the time one call takes, so a decision falling due is not held up)."""
        if max_items is None or len(self.pending) <= max_items:
            items, self.pending = self.pending, []
        else:
            items, self.pending = self.pending[:max_items], self.pending[max_items:]
        for d, i, m, raw, wall in items:
            try:
                fields = {k: _clean(getattr(m, k)) for k in m.get_fieldnames()}
            except Exception:
                fields = {}
            self.write(f"/mavlink/{d}", {"vehicle": i, "sysid": m.get_srcSystem() if d == "in" else i + 1,
                                         "msgid": m.get_msgId(), "type": m.get_type(),
                                         "raw": base64.b64encode(raw).decode(), "fields": fields}, wall)
        self.maybe_flush()

    def fix(self, topic: str, lat: float, lon: float, alt: float, wall: float) -> None:
        self.write(topic, {"timestamp": _ts(self._unix(wall) * 1e-9), "frame_id": topic,
                           "latitude": lat, "longitude": lon, "altitude": alt,
                           "position_covariance": [0.0] * 9, "position_covariance_type": 0},
                   wall, LOCATION_FIX)

    def scene(self, entities: list[dict], wall: float) -> None:
        ts = _ts(self._unix(wall) * 1e-9)
        for e in entities:
            e.setdefault("timestamp", ts)
            e.setdefault("frame_id", "map")
            e.setdefault("lifetime", {"sec": 0, "nsec": 0})
            e.setdefault("frame_locked", False)
            for k in ("metadata", "arrows", "cubes", "spheres", "cylinders", "lines", "triangles",
                      "texts", "models"):
                e.setdefault(k, [])
        self.write("/scene", {"deletions": [], "entities": entities}, wall, SCENE_UPDATE)

    def maybe_flush(self, force: bool = False) -> None:
        now = time.monotonic()
        if force or now - self._last_flush >= self.flush_s:
            self.w.flush()
            self._last_flush = now

    def close(self) -> None:
        if self.closed:
            return
        self.drain()
        self.w.finish()
        self.f.close()
        self.closed = True


def _records(path: str):
    """The MCAP records of a file, up to its last whole chunk when truncated."""
    from mcap.stream_reader import StreamReader
    with open(path, "rb") as f:
        it = StreamReader(f).records
        while True:
            try:
                yield next(it)
            except StopIteration:
                return
            except Exception:  # truncated tail (a killed writer): stop at the last whole chunk
                return


def read(path: str, topics: set[str] | None = None):
    """Yield (topic, log_time ns, decoded JSON) from a flight log, complete or truncated."""
    from mcap.records import Channel, Message
    chans: dict[int, str] = {}
    for r in _records(path):
        if isinstance(r, Channel):
            chans[r.id] = r.topic
        elif isinstance(r, Message):
            topic = chans.get(r.channel_id)
            if topic is None or (topics is not None and topic not in topics):
                continue
            try:
                yield topic, r.log_time, json.loads(r.data)
            except ValueError:
                continue


def read_metadata(path: str) -> dict[str, dict[str, str]]:
    """The MCAP metadata records of a flight log (name → {key: value}), truncated or not."""
    from mcap.records import Metadata
    return {r.name: dict(r.metadata) for r in _records(path) if isinstance(r, Metadata)}
