"""The mission schema: one definition, used by the env, the SITL and the bridge.

A mission file is YAML. Distances and speeds are in *env units* (``u``, ``u/s``); the
``world.metres_per_unit`` scale and ``world.origin`` map them to metres and WGS-84 for
MAVLink. Angles are in degrees in the file and in radians in the code.

Validation is strict: unknown keys, wrong types, out-of-range values, missing fields and
duplicate keys all raise :class:`MissionError` whose message names the file, the line,
the field and the problem, e.g. ``s4.yaml:14: uav.max_speed: Input should be greater than 0``.
"""

from __future__ import annotations

import hashlib
import json
import re
from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import Field, ValidationError, model_validator

from uavbridge.errors import MissionError
from uavbridge.mission_realism import Response, Sensors, Wind
from uavbridge.mission_types import NonNeg, Pos, PosPositive, Range, _Float, _Strict


def _missions_dir() -> Path:
    try:  # installed: uavbridge.missions maps to the repository's missions/ folder
        import uavbridge.missions as pkg
        return Path(pkg.__file__).resolve().parent
    except ImportError:  # running from a bare checkout
        return Path(__file__).resolve().parent.parent / "missions"


MISSIONS_DIR = _missions_dir()

class Region(_Float):
    """An axis-aligned box in env units."""

    x: Range
    y: Range

    def contains(self, other: Region) -> bool:
        return (self.x.min >= other.x.min and self.x.max <= other.x.max
                and self.y.min >= other.y.min and self.y.max <= other.y.max)


class GeoOrigin(_Float):
    lat: Annotated[float, Field(ge=-90, le=90)]
    lon: Annotated[float, Field(ge=-180, le=180)]
    alt: Annotated[float, Field(ge=-500, le=9000)]
    """Ground altitude AMSL of the origin, metres."""


class World(_Float):
    bounds: Region
    dt: Annotated[float, Field(gt=0, le=5)]
    """Control period of the env and of the bridge, seconds."""
    max_steps: Annotated[int, Field(ge=1, le=100_000, strict=True)]
    origin: GeoOrigin
    metres_per_unit: Annotated[float, Field(gt=0, le=100_000)]
    altitude: Annotated[float, Field(gt=0, le=5000)]
    """Cruise altitude above the origin, metres (the plane the 2-D task lives in)."""
    wind: Wind | None = None
    """Mean wind and gusts (``uavbridge/mission_realism.py``); absent: calm air."""


class Limits(_Float):
    """Kinematic limits of the shared vehicle model (see ``sim/vehicle.py``)."""

    radius: PosPositive
    min_speed: NonNeg
    max_speed: PosPositive
    max_accel: PosPositive
    max_turn_rate_deg: Annotated[float, Field(gt=0, le=720)]
    max_bank_deg: Annotated[float, Field(ge=0, lt=89)] = 0.0
    """Bank limit, 0 = none. Turn rate is also capped at g·tan(bank)/v."""
    max_climb_rate: Annotated[float, Field(gt=0, le=100)] = 5.0
    """Metres per second."""

    @model_validator(mode="after")
    def _speeds(self) -> Limits:
        if self.min_speed > self.max_speed:
            raise ValueError(f"min_speed ({self.min_speed}) exceeds max_speed ({self.max_speed})")
        return self


class UavSpec(Limits):
    count: Annotated[int, Field(ge=1, le=253, strict=True)]
    """At most 253: MAVLink system ids 1…253 (254 and 255 go to the tracker and a GCS)."""
    detection_radius: PosPositive
    view_angle_deg: Annotated[float, Field(gt=0, le=360)]
    spawn: Region
    spawn_separation: NonNeg = 0.2
    """Minimum distance between UAVs at spawn (when the region allows)."""
    spawn_heading_deg: Annotated[float, Field(ge=-360, le=360)] | None = None
    """Initial heading (0 = +x, counter-clockwise); None draws it at random."""
    response: Response | None = None
    """Airframe response (``uavbridge/mission_realism.py``); absent: ArduPlane's defaults."""
    model: Literal["fixed_wing", "point_mass"] = "fixed_wing"
    """``point_mass``: the holonomic point mass of the paper's MPE world (``sim/vehicle.py``;
    ``max_turn_rate_deg`` and ``max_bank_deg`` unused); env only, the SITL flies fixed wings."""


class Motion(_Float):
    model: Literal["static", "route", "random_waypoints"]
    waypoints: list[tuple[Pos, Pos]] = []
    """``route``: the waypoints, flown in order and looped."""
    region: Region | None = None
    """``random_waypoints``: where waypoints are drawn; default: the spawn region."""
    waypoint_radius: PosPositive = 0.05
    separation: PosPositive | None = None
    """Moving targets steer apart when closer than this (u), never out of ``region``;
    unset: they ignore each other.
    Two rings can both be flown only if their targets are ≥ 2 × ``ring.outer`` apart
    (a UAV counts for its nearest target)."""

    @model_validator(mode="after")
    def _need_waypoints(self) -> Motion:
        if self.model == "route" and len(self.waypoints) < 1:
            raise ValueError("model 'route' needs at least one waypoint")
        if self.model != "route" and self.waypoints:
            raise ValueError(f"waypoints are only used by model 'route', not '{self.model}'")
        return self


class TargetSpec(Limits):
    max_speed: NonNeg  # a static target may have 0
    count: Annotated[int, Field(ge=1, le=8, strict=True)]
    spawn: Region
    motion: Motion


class Circle(_Float):
    x: Pos
    y: Pos
    radius: PosPositive


class RandomObstacles(_Float):
    count: Annotated[int, Field(ge=0, le=32, strict=True)]
    radius: Range
    region: Region
    clearance: NonNeg = 0.1
    """Minimum gap to spawn regions, targets and other obstacles, env units."""


class ObstacleSpec(_Strict):
    fixed: list[Circle] = []
    random: RandomObstacles | None = None

    @property
    def max_count(self) -> int:
        return len(self.fixed) + (self.random.count if self.random else 0)


class Ring(_Float):
    inner: NonNeg
    outer: PosPositive

    @model_validator(mode="after")
    def _ordered(self) -> Ring:
        if self.outer <= self.inner:
            raise ValueError(f"outer ({self.outer}) must exceed inner ({self.inner})")
        return self


class Task(_Float):
    kind: Literal["encircle", "reach"]
    """encircle: k UAVs per target inside the ring, spread by angle; reach: all inside."""
    uavs_per_target: Annotated[int, Field(ge=1, le=16, strict=True)]
    ring: Ring
    angle_tolerance_deg: Annotated[float, Field(ge=0, le=360)]
    hold_steps: Annotated[int, Field(ge=1, le=10_000, strict=True)]


class Rewards(_Float):
    """Table II of the paper, per UAV."""

    task_completion: Pos = 10.0
    target_detection: Pos = 1.0
    step: Pos = -0.1
    collision: Pos = -1.0
    out_of_bounds: Pos = -1.0
    on_failure: Literal["end", "continue"] = "end"
    """``end``: a collision or leaving the bounds ends the episode; ``continue``: it is
    penalized (``collision``, ``out_of_bounds``) every step it lasts and the episode goes
    on, as in the paper's MPE world (docs/design.md, "Failure semantics")."""
    failure_penalty: Annotated[float, Field(le=0, allow_inf_nan=False)] = 0.0
    """Added to every UAV's reward at the step an episode ends in a failure (``end`` only):
    the step cost the failure escapes. ``step·γ/(1 − γ)`` (−9.9 for −0.1 at γ 0.99) makes
    failing never better than flying on, for every learner with a discount ≤ γ."""


class Apf(_Float):
    """The potential-field model of Eq. 12–15 (``sim/apf.py``): Critic2 and the apf expert.

    Forces are the gradients of the paper's potentials: attraction ``ε·d`` toward the
    UAV's encirclement slot, repulsion ``η·(1/d − 1/d0)/d²`` from obstacles, other UAVs
    and the bounds inside ``d0`` (``d`` measured surface to surface).
    """

    attraction: PosPositive = 2.0
    """ε: also the gain of the slot-spacing speed correction (per rad of phase error)."""
    repulsion: PosPositive = 0.024
    d0_obstacle: PosPositive = 0.25
    d0_uav: PosPositive = 0.3
    d0_bounds: PosPositive = 0.3
    horizon: Annotated[float, Field(ge=0, le=60)] = 1.5
    """Seconds ahead: UAV–UAV repulsion uses the closest approach within this horizon."""
    max_force: PosPositive = 20.0


class Mission(_Strict):
    name: Annotated[str, Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_.-]+$")]
    description: str = ""
    seed: Annotated[int, Field(ge=0, lt=2**63)]
    world: World
    uav: UavSpec
    targets: TargetSpec
    obstacles: ObstacleSpec = ObstacleSpec()
    task: Task
    rewards: Rewards = Rewards()
    apf: Apf = Apf()
    sensors: Sensors | None = None
    """GPS and attitude sensing (``uavbridge/mission_realism.py``); absent: ArduPilot's defaults."""

    @model_validator(mode="after")
    def _consistent(self) -> Mission:
        # Cross-field checks; each message starts with the field it is about, so the
        # loader can point at that field's line.
        b = self.world.bounds
        if not self.uav.spawn.contains(b):
            raise ValueError("uav.spawn: lies outside world.bounds")
        if not self.targets.spawn.contains(b):
            raise ValueError("targets.spawn: lies outside world.bounds")
        m = self.targets.motion
        if m.region is not None and not m.region.contains(b):
            raise ValueError("targets.motion.region: lies outside world.bounds")
        for i, (x, y) in enumerate(m.waypoints):
            if not (b.x.min <= x <= b.x.max and b.y.min <= y <= b.y.max):
                raise ValueError(f"targets.motion.waypoints[{i}]: lies outside world.bounds")
        for i, c in enumerate(self.obstacles.fixed):
            if not (b.x.min <= c.x <= b.x.max and b.y.min <= c.y <= b.y.max):
                raise ValueError(f"obstacles.fixed[{i}]: lies outside world.bounds")
        r = self.obstacles.random
        if r is not None and not r.region.contains(b):
            raise ValueError("obstacles.random.region: lies outside world.bounds")
        need = self.task.uavs_per_target * self.targets.count
        if self.task.kind == "encircle" and need != self.uav.count:
            raise ValueError(f"task.uavs_per_target: × targets.count = {need} but uav.count = "
                             f"{self.uav.count}")
        if self.task.kind == "reach" and need > self.uav.count:
            raise ValueError(f"task.uavs_per_target: the task needs {need} UAVs but uav.count = "
                             f"{self.uav.count}")
        if m.model == "static" and self.targets.min_speed > 0:
            raise ValueError("targets.min_speed: must be 0 for motion model 'static'")
        if m.model != "static" and self.targets.max_speed <= 0:
            raise ValueError(f"targets.max_speed: must be > 0 for motion model '{m.model}'")
        if self.rewards.on_failure == "continue" and self.rewards.failure_penalty != 0:
            raise ValueError("rewards.failure_penalty: only an episode that ends on a failure "
                             "(on_failure: end) pays it")
        if self.targets.max_speed >= self.uav.max_speed:
            raise ValueError("targets.max_speed: must be below uav.max_speed (or no UAV can "
                             "catch up)")
        return self

    # -- derived quantities used by env, SITL and bridge alike -------------------------
    @property
    def content_hash(self) -> str:
        """sha256 of the canonical JSON form: equal missions hash equal, whatever the YAML."""
        return self._hash()

    @property
    def flight_hash(self) -> str:
        """sha256 of the canonical JSON form without ``apf:`` and the realism blocks. The
        field is training-only (Critic2 and the apf expert read it; an actor does not), and
        wind, airframe response and sensors change the world an actor flies, not what it
        sees or commands; so a policy checkpoint checks this hash: tuning the field or the
        weather leaves trained actors loadable. The failure semantics (``rewards.on_failure``,
        ``rewards.failure_penalty``) are left out too: they price and end training episodes,
        an actor never sees them. Resuming a run still checks
        :attr:`content_hash`, since the run's world would change."""
        return self._hash(exclude={"apf"}, realism=False, failure=False)

    @property
    def legacy_content_hash(self) -> str:
        """:attr:`content_hash` without the failure semantics and the realism blocks: what
        a checkpoint written before ``flight_hash`` existed recorded. Neither existed then;
        the failure fields are training-only and the weather, response and sensors change
        the world, not the actor's interface (see :attr:`flight_hash`), so such a
        checkpoint flies a mission with a wind block as ``eval`` and ``bench/reality_gap.py``
        give it."""
        return self._hash(failure=False, realism=False)

    def _hash(self, exclude: set[str] | None = None, realism: bool = True,
              failure: bool = True) -> str:
        ex: dict = {k: True for k in exclude or ()}
        # Fields added after a mission format shipped are left out while unset, so the
        # missions (and checkpoints) that predate them keep their hashes.
        if self.targets.motion.separation is None:
            ex["targets"] = {"motion": {"separation"}}
        if self.world.wind is None or not realism:
            ex["world"] = {"wind"}
        if self.uav.response is None or not realism:
            ex["uav"] = {"response"}
        if self.sensors is None or not realism:
            ex["sensors"] = True
        if self.uav.model == "fixed_wing":
            ex.setdefault("uav", set()).add("model")
        r = self.rewards
        fail = {k for k, d in (("on_failure", "end"), ("failure_penalty", 0.0))
                if not failure or getattr(r, k) == d}
        if fail:
            ex["rewards"] = fail
        blob = json.dumps(self.model_dump(mode="json", exclude=ex), sort_keys=True).encode()
        return hashlib.sha256(blob).hexdigest()

    @property
    def num_obstacles(self) -> int:
        return self.obstacles.max_count

    @property
    def extent(self) -> float:
        """Half the largest side of the world: the length that normalizes observations."""
        b = self.world.bounds
        return 0.5 * max(b.x.max - b.x.min, b.y.max - b.y.min)

    def to_local_metres(self, x: float, y: float) -> tuple[float, float]:
        """Env (x east, y north) units → metres east, north of the origin."""
        s = self.world.metres_per_unit
        return x * s, y * s


# -- loading ----------------------------------------------------------------------------
class _UniqueKeyLoader(yaml.SafeLoader):
    pass


def _construct_mapping(loader: yaml.SafeLoader, node: yaml.MappingNode, deep: bool = False):
    seen: dict[Any, int] = {}
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if key in seen:
            raise MissionError(f"{loader.name}:{key_node.start_mark.line + 1}: "
                               f"duplicate key '{key}' (first on line {seen[key]})")
        seen[key] = key_node.start_mark.line + 1
    return loader.construct_mapping(node, deep=deep)


_UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


def _line_of(root: yaml.Node | None, loc: tuple[Any, ...]) -> int | None:
    """The 1-based line of the YAML node at pydantic error path ``loc`` (deepest found)."""
    node, line = root, (root.start_mark.line + 1 if root is not None else None)
    for part in loc:
        if isinstance(node, yaml.MappingNode):
            nxt = None
            for k, v in node.value:
                if k.value == part:
                    nxt, line = v, k.start_mark.line + 1
                    break
            node = nxt
        elif isinstance(node, yaml.SequenceNode) and isinstance(part, int) and part < len(node.value):
            node = node.value[part]
            line = node.start_mark.line + 1
        else:
            break
        if node is None:
            break
    return line


_FIELD_MSG = re.compile(r"^([a-z_]+(?:\.[a-z_]+|\[\d+\])*): (.*)$", re.S)


def _fmt_loc(loc: tuple[Any, ...]) -> str:
    out = ""
    for p in loc:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out or "(top level)"


def parse_mission(text: str, source: str = "<string>") -> Mission:
    """Parse and validate mission YAML text; ``source`` names it in error messages."""
    try:
        loader = _UniqueKeyLoader(text)
        loader.name = source
        try:
            root = loader.get_single_node()
        finally:
            loader.dispose()
        loader = _UniqueKeyLoader(text)
        loader.name = source
        try:
            data = loader.get_single_data()
        finally:
            loader.dispose()
    except yaml.MarkedYAMLError as e:
        mark = e.problem_mark or e.context_mark
        line = f":{mark.line + 1}" if mark is not None else ""
        raise MissionError(f"{source}{line}: invalid YAML: {e.problem or e.context}") from None
    except yaml.YAMLError as e:
        raise MissionError(f"{source}: invalid YAML: {e}") from None
    if not isinstance(data, dict):
        raise MissionError(f"{source}: a mission must be a mapping of fields, got "
                           f"{type(data).__name__}")
    try:
        return Mission.model_validate(data)
    except ValidationError as e:
        err = e.errors()[0]
        loc = tuple(p for p in err["loc"] if not (isinstance(p, str) and p.startswith("function-")))
        msg = err["msg"].removeprefix("Value error, ")
        if not loc and (m := _FIELD_MSG.match(msg)):  # a cross-field check names its field
            loc = tuple(int(p) if p.isdigit() else p for p in re.findall(r"[^.\[\]]+", m[1]))
            msg = m[2]
        line = _line_of(root, loc)
        where = f"{source}:{line}" if line else source
        more = f" (+{len(e.errors()) - 1} more)" if len(e.errors()) > 1 else ""
        raise MissionError(f"{where}: {_fmt_loc(loc)}: {msg}{more}") from None


def resolve_mission_path(name_or_path: str | Path) -> Path:
    """``s4`` → the packaged ``missions/s4.yaml``; anything with a suffix or slash is a path."""
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml") or len(p.parts) > 1:
        return p
    return MISSIONS_DIR / f"{p}.yaml"


def load_mission(name_or_path: str | Path) -> Mission:
    path = resolve_mission_path(name_or_path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        known = ", ".join(sorted(q.stem for q in MISSIONS_DIR.glob("*.yaml")))
        raise MissionError(f"{path}: no such mission file (packaged missions: {known})") from None
    except (OSError, UnicodeDecodeError) as e:
        raise MissionError(f"{path}: cannot read: {e}") from None
    return parse_mission(text, source=str(path))

