"""The declarative town file format (YAML or JSON) and its validation.

A town is a road network (nodes joined by roads with lanes each way; nodes where three or more roads meet
are junctions, a node may be a roundabout) plus scenery: sidewalks, crosswalks, buildings, vegetation and
props. Every error names the file, the key path and the bad value.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from covlm_mj.towns.layout_checks import coincident_nodes, degenerate_piece, overlapping_roads

COORDINATE_LIMIT_M = 100_000.0  # |x|, |y| at most 100 km: far beyond any town, far below float trouble
Coordinate = Annotated[float, Field(ge=-COORDINATE_LIMIT_M, le=COORDINATE_LIMIT_M)]
Point = tuple[Coordinate, Coordinate]


class TownFileError(ValueError):
    """A town file that cannot be read or does not validate; the message names file, key and problem."""


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class RoadSpec(_Model):
    """A road between two nodes; `lanes` = [forward (from -> to), backward] lane counts."""

    id: str
    start: str = Field(alias="from")
    end: str = Field(alias="to")
    lanes: tuple[int, int] = (1, 1)
    lane_width: float | None = Field(default=None, gt=2.0, le=6.0)
    sidewalk: float | None = Field(default=None, ge=0.0, le=8.0)
    via: tuple[Point, ...] = ()
    speed_limit_kmh: float = Field(default=30.0, gt=0.0)

    @field_validator("lanes")
    @classmethod
    def _lanes(cls, v: tuple[int, int]) -> tuple[int, int]:
        if min(v) < 0 or max(v) > 4 or sum(v) < 1:
            raise ValueError(f"lane counts must be 0-4 each way and at least one lane in all, got {list(v)}")
        return v


class JunctionSpec(_Model):
    """Per-node options; nodes with three or more roads are junctions without being listed here."""

    node: str
    type: Literal["auto", "roundabout"] = "auto"
    radius: float | None = Field(default=None, gt=6.0, le=60.0)


class CrosswalkSpec(_Model):
    """Zebra stripes across a road at distance `s` (m) from its start; negative `s` counts from its end."""

    road: str
    s: float
    width: float = Field(default=3.0, gt=0.5, le=8.0)


class BuildingSpec(_Model):
    """One building footprint (centre, size x/y, yaw in degrees)."""

    center: Point
    size: Point
    height: float = Field(default=8.0, gt=0.5, le=200.0)
    yaw: float = 0.0
    kind: Literal["house", "shop", "office", "tower"] = "house"

    @field_validator("size")
    @classmethod
    def _size(cls, v: Point) -> Point:
        if min(v) <= 0.5:
            raise ValueError(f"building sizes must be > 0.5 m, got {list(v)}")
        return v


class BuildingRowSpec(_Model):
    """Buildings standing right of the line `start` -> `end`, fronts on the line; sizes drawn (seeded)."""

    start: Point
    end: Point
    depth: float = Field(default=10.0, gt=1.0)
    width: tuple[float, float] = (8.0, 14.0)
    height: tuple[float, float] = (5.0, 12.0)
    gap: float = Field(default=2.0, ge=0.0)
    kind: Literal["house", "shop", "office", "tower"] = "house"


class ParkSpec(_Model):
    """A grass area (polygon) with `trees` trees placed at seeded random spots inside it."""

    polygon: tuple[Point, ...]
    trees: int = Field(default=0, ge=0, le=500)

    @field_validator("polygon")
    @classmethod
    def _polygon(cls, v: tuple[Point, ...]) -> tuple[Point, ...]:
        if len(v) < 3:
            raise ValueError(f"a polygon needs at least 3 points, got {len(v)}")
        return v


class TreeRowSpec(_Model):
    """Trees every `spacing` metres from `start` to `end`."""

    start: Point
    end: Point
    spacing: float = Field(default=10.0, gt=1.0)


class PropSpec(_Model):
    """A single prop: a pole (street light / sign), a traffic cone or a barrier."""

    type: Literal["pole", "cone", "barrier"]
    at: Point
    yaw: float = 0.0


class StreetLightSpec(_Model):
    """Poles along a road's right-hand sidewalk every `spacing` metres."""

    road: str
    spacing: float = Field(default=30.0, gt=5.0)


class ConstructionZoneSpec(_Model):
    """Cones and barriers that narrow the outermost forward lane of `road` between s = start and end (m)."""

    road: str
    start: float = Field(ge=0.0)
    end: float
    intrusion: float = Field(default=1.0, gt=0.0, le=2.5)
    direction: Literal["forward", "backward"] = "forward"

    @model_validator(mode="after")
    def _order(self) -> ConstructionZoneSpec:
        if self.end <= self.start:
            raise ValueError(f"end ({self.end}) must be greater than start ({self.start})")
        return self


Width = Annotated[float, Field(ge=0.0, le=40.0)]
LaneKind = Literal["driving", "road", "shoulder", "sidewalk", "median", "parking"]


class StripSpec(_Model):
    """One lane given point by point (imported towns): its centre line in the direction of travel (right
    lanes along the road's line, left lanes against it) and its width at each point. `driving` lanes are
    lanes of the lane graph (with their successors, as `<lane road>:<id>` keys); the other kinds are drawn
    surfaces: `road` (paved, not routed), `shoulder`, `sidewalk`, `median`, `parking`."""

    id: int
    kind: LaneKind
    center: tuple[Point, ...] = Field(min_length=2)
    widths: Width | tuple[Width, ...]  # one per centre point, or one for all
    successors: tuple[str, ...] = ()

    @model_validator(mode="after")
    def _widths(self) -> StripSpec:
        if isinstance(self.widths, tuple) and len(self.widths) != len(self.center):
            raise ValueError(f"{len(self.widths)} widths for {len(self.center)} centre points")
        return self

    def width_at_points(self) -> tuple[float, ...]:
        """The width at each centre point."""
        return self.widths if isinstance(self.widths, tuple) else (self.widths,) * len(self.center)


class LaneRoadSpec(_Model):
    """A road (one lane section of an imported road) given lane by lane; `junction` names the junction a
    connecting road belongs to (its driving lanes become junction connectors)."""

    id: str
    junction: str | None = None
    speed_limit_kmh: float = Field(default=30.0, gt=0.0)
    line: tuple[Point, ...] = Field(min_length=2)
    lanes: tuple[StripSpec, ...]


class SignalControllerSpec(_Model):
    """A signalised junction (CARLA's traffic-light group): its phases get green one after another, each
    for `green_s`, then yellow for `yellow_s`, then an all-red clearance of `all_red_s` before the next
    phase (CARLA's defaults: 10, 3 and 2 s). `offset_s` fixes where the cycle starts; None draws it from
    the episode's seed."""

    id: str
    green_s: float = Field(default=10.0, gt=0.0, le=600.0)
    yellow_s: float = Field(default=3.0, gt=0.0, le=60.0)
    all_red_s: float = Field(default=2.0, ge=0.0, le=60.0)
    offset_s: float | None = Field(default=None, ge=0.0)


class SignalSpec(_Model):
    """One traffic light (an OpenDRIVE `<signal>` of type 1000001): it guards the entry of `lanes` (lane
    keys `<lane road>:<id>`, usually junction connectors; each one's start is its stop line) and shows
    green in phase `phase` of its controller. `at`/`heading_deg` place the drawn light (None: beside the
    stop line of its first lane, facing the traffic)."""

    id: str
    controller: str
    phase: int = Field(ge=0, le=31)
    lanes: tuple[str, ...] = Field(min_length=1)
    at: Point | None = None
    heading_deg: float | None = None


class TownSpec(_Model):
    """A whole town: the road network and its scenery."""

    name: str
    description: str = ""
    seed: int = 0
    lane_width: float = Field(default=3.5, gt=2.0, le=6.0)
    sidewalk_width: float = Field(default=2.5, ge=0.0, le=8.0)
    nodes: dict[str, Point] = {}
    roads: tuple[RoadSpec, ...] = ()
    lane_roads: tuple[LaneRoadSpec, ...] = ()
    junctions: tuple[JunctionSpec, ...] = ()
    crosswalks: tuple[CrosswalkSpec, ...] = ()
    buildings: tuple[BuildingSpec, ...] = ()
    building_rows: tuple[BuildingRowSpec, ...] = ()
    parks: tuple[ParkSpec, ...] = ()
    tree_rows: tuple[TreeRowSpec, ...] = ()
    props: tuple[PropSpec, ...] = ()
    trees: tuple[Point, ...] = ()
    street_lights: tuple[StreetLightSpec, ...] = ()
    construction_zones: tuple[ConstructionZoneSpec, ...] = ()
    signal_controllers: tuple[SignalControllerSpec, ...] = ()
    signals: tuple[SignalSpec, ...] = ()

    @model_validator(mode="after")
    def _references(self) -> TownSpec:
        if not self.roads and not self.lane_roads:
            raise ValueError("roads: a town needs at least one road")
        known = _names(self.nodes)
        road_ids: set[str] = set()
        for i, road in enumerate(self.roads):
            for key, node in (("from", road.start), ("to", road.end)):
                if node not in self.nodes:
                    raise ValueError(f"roads[{i}].{key}: unknown node {node!r} (known: {known})")
            if road.start == road.end:
                raise ValueError(f"roads[{i}]: from and to are the same node {road.start!r}")
            if road.id in road_ids:
                raise ValueError(f"roads[{i}].id: duplicate road id {road.id!r}")
            road_ids.add(road.id)
        self._check_layout()
        for i, junction in enumerate(self.junctions):
            if junction.node not in self.nodes:
                raise ValueError(f"junctions[{i}].node: unknown node {junction.node!r} (known: {known})")
        road_ids |= self._check_lane_roads()
        roads = _names(road_ids)
        for group in ("crosswalks", "street_lights", "construction_zones"):
            for i, item in enumerate(getattr(self, group)):
                if item.road not in road_ids:
                    raise ValueError(f"{group}[{i}].road: unknown road {item.road!r} (known: {roads})")
        self._check_signals()
        return self

    def _check_signals(self) -> None:
        """Unique controller and signal ids; each signal names a known controller (its lanes are checked
        against the built network, where generated towns get their lane keys)."""
        controllers: set[str] = set()
        for i, c in enumerate(self.signal_controllers):
            if c.id in controllers:
                raise ValueError(f"signal_controllers[{i}].id: duplicate controller id {c.id!r}")
            controllers.add(c.id)
        ids: set[str] = set()
        for i, sig in enumerate(self.signals):
            if sig.id in ids:
                raise ValueError(f"signals[{i}].id: duplicate signal id {sig.id!r}")
            ids.add(sig.id)
            if sig.controller not in controllers:
                known = _names(controllers) or "none: add signal_controllers"
                raise ValueError(
                    f"signals[{i}].controller: unknown controller {sig.controller!r} (known: {known})"
                )

    def _check_lane_roads(self) -> set[str]:
        """Unique lane-road ids and lane keys; successors name driving lanes. Returns the routed road ids."""
        keys: dict[str, str] = {}
        ids: set[str] = set()
        for i, road in enumerate(self.lane_roads):
            if road.id in ids:
                raise ValueError(f"lane_roads[{i}].id: duplicate lane road id {road.id!r}")
            ids.add(road.id)
            for j, lane in enumerate(road.lanes):
                key = f"{road.id}:{lane.id}"
                if key in keys:
                    raise ValueError(f"lane_roads[{i}].lanes[{j}].id: duplicate lane {key!r}")
                keys[key] = lane.kind
        for i, road in enumerate(self.lane_roads):
            for j, lane in enumerate(road.lanes):
                for k, succ in enumerate(lane.successors):
                    if keys.get(succ) != "driving" or lane.kind != "driving":
                        raise ValueError(
                            f"lane_roads[{i}].lanes[{j}].successors[{k}]: {succ!r} is not a driving lane "
                            "(successors join driving lanes to driving lanes)"
                        )
        return {
            r.id
            for r in self.lane_roads
            if r.junction is None and any(ln.kind == "driving" for ln in r.lanes)
        }

    def _check_layout(self) -> None:
        """Distinct nodes, roads with length, no roads overlapping away from their shared nodes."""
        problem = coincident_nodes(self.nodes)
        if problem:
            raise ValueError(f"nodes: {problem}")
        shapes = []
        for i, road in enumerate(self.roads):
            points = [self.nodes[road.start], *road.via, self.nodes[road.end]]
            bad = degenerate_piece(points)
            if bad is not None:
                raise ValueError(
                    f"roads[{i}] (id {road.id!r}): point {bad} of from/via/to repeats the one before it "
                    f"({list(points[bad])}): a road needs length between its points"
                )
            half = sum(road.lanes) * (road.lane_width or self.lane_width) / 2.0
            shapes.append((road.id, road.start, road.end, points, half))
        problem = overlapping_roads(shapes) if shapes else None
        if problem:
            raise ValueError(f"roads: {problem}")

    def road(self, road_id: str) -> RoadSpec:
        """The road with this id."""
        return next(r for r in self.roads if r.id == road_id)


def _names(ids) -> str:
    """Ids for a one-line message: sorted, and quoted where one holds a newline or another control."""
    return ", ".join(i if i.isprintable() else repr(i) for i in sorted(ids))


def _format_error(path: Path, err: ValidationError) -> str:
    first = err.errors()[0]
    loc = "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in first["loc"]).lstrip(".")
    msg = first["msg"].removeprefix("Value error, ")
    where = f"{loc}: " if loc else ""
    bad = "" if first["type"] in ("value_error", "missing") else f" (got {first.get('input')!r})"
    more = f" [+{err.error_count() - 1} more errors]" if err.error_count() > 1 else ""
    return f"{path}: {where}{msg}{bad}{more}"


def parse_town_spec(data: object, source: Path | str = "<town>") -> TownSpec:
    """Validate an already-parsed town mapping; errors name `source`, the key path and the bad value."""
    try:
        return TownSpec.model_validate(data)
    except ValidationError as err:
        raise TownFileError(_format_error(Path(source), err)) from None


def load_town_spec(path: Path | str) -> TownSpec:
    """Read and validate a town file (.yaml, .yml or .json)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as err:
        raise TownFileError(f"{path}: cannot read town file ({err.strerror})") from None
    except UnicodeDecodeError as err:
        raise TownFileError(f"{path}: not UTF-8 text (byte {err.start}: {err.reason})") from None
    try:
        # libyaml's loader where PyYAML has it: imported towns are large (Town03: 0.5 MB, 40 s pure Python)
        loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
        data = json.loads(text) if path.suffix == ".json" else yaml.load(text, Loader=loader)
    except (yaml.YAMLError, json.JSONDecodeError) as err:
        raise TownFileError(f"{path}: not valid {path.suffix.lstrip('.').upper() or 'YAML'}: {err}") from None
    if not isinstance(data, dict):
        raise TownFileError(f"{path}: a town file must be a mapping at top level, got {type(data).__name__}")
    return parse_town_spec(data, path)
