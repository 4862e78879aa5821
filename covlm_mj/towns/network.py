"""The road network built from a town spec: roads, lanes, junction connectors, roundabouts, projection.

Right-hand traffic. A road's forward lanes (driving from its `from` node to its `to` node) lie right of its
centreline, backward lanes left; lane number 0 is the innermost. Roads stop at each junction's clearance
radius; inside a junction, connector lanes (cubic curves) join every incoming lane to the same-numbered
lane of every other road. A roundabout is a counter-clockwise ring of arc lanes with entry and exit
connectors. The network, not the rendered mesh, is the source of truth for lanes and deviations.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum
from typing import Literal

import numpy as np

from covlm_mj.towns.geometry import Polyline, arc, bezier_connector, catmull_rom, wrap_angle
from covlm_mj.towns.schema import RoadSpec, TownSpec

DEFAULT_RING_RADIUS = 14.0
STRAIGHT_TOLERANCE = np.deg2rad(35.0)


class RoadOption(IntEnum):
    """What a route does at a waypoint, as CARLA's global planner names it."""

    LANEFOLLOW = 0
    LEFT = 1
    RIGHT = 2
    STRAIGHT = 3


@dataclass
class Lane:
    """One directed lane: a centreline with its width, what it is part of and where it leads."""

    index: int
    key: str
    kind: Literal["road", "connector", "ring"]
    centerline: Polyline
    width: float
    option: RoadOption
    speed_limit_kmh: float
    road: str | None = None
    junction: str | None = None
    lane_number: int = 0
    successors: list[int] = field(default_factory=list)
    predecessors: list[int] = field(default_factory=list)

    @property
    def length(self) -> float:
        """Centreline length (m)."""
        return self.centerline.length


@dataclass
class Road:
    """A road's trimmed centreline, widths and lanes (indices into `RoadNetwork.lanes`)."""

    spec: RoadSpec
    centerline: Polyline
    lane_width: float
    sidewalk: float
    forward: list[int] = field(default_factory=list)
    backward: list[int] = field(default_factory=list)

    @property
    def right_width(self) -> float:
        """Carriageway width right of the centreline (forward lanes)."""
        return self.spec.lanes[0] * self.lane_width

    @property
    def left_width(self) -> float:
        """Carriageway width left of the centreline (backward lanes)."""
        return self.spec.lanes[1] * self.lane_width


@dataclass
class Junction:
    """A node of the network: a dead end, a bend, a T / 4-way / multi-way junction or a roundabout."""

    node: str
    center: np.ndarray
    kind: Literal["dead_end", "bend", "T", "4-way", "multi", "roundabout"]
    radius: float  # where its roads stop (m from the centre)
    roads: list[tuple[str, bool]]  # (road id, the road starts here)
    ring_radius: float = 0.0
    ring_width: float = 0.0


@dataclass(frozen=True)
class LanePoint:
    """A point located on the network: lane index, arc length, lateral offset (left +), heading error."""

    lane: int
    s: float
    d: float
    heading_error: float


class RoadNetwork:
    """All lanes of a town and their connectivity, with fast point-to-lane projection."""

    def __init__(self, spec: TownSpec):
        self.spec = spec
        self.lanes: list[Lane] = []
        self.roads: dict[str, Road] = {}
        self.junctions: dict[str, Junction] = {}
        self._build_junctions()
        self._build_roads()
        for junction in self.junctions.values():
            if junction.kind == "roundabout":
                self._connect_roundabout(junction)
            elif junction.kind != "dead_end":
                self._connect_junction(junction)
        if spec.lane_roads:
            self._build_explicit()
        self._index_segments()

    # --- construction ---------------------------------------------------------------------------
    def _raw_centerline(self, road: RoadSpec) -> np.ndarray:
        pts = np.array([self.spec.nodes[road.start], *road.via, self.spec.nodes[road.end]], dtype=float)
        return catmull_rom(pts, step=1.0) if road.via else Polyline(pts).resample(1.0).points

    def _build_junctions(self) -> None:
        options = {j.node: j for j in self.spec.junctions}
        incident: dict[str, list[tuple[str, bool]]] = {n: [] for n in self.spec.nodes}
        for road in self.spec.roads:
            incident[road.start].append((road.id, True))
            incident[road.end].append((road.id, False))
        for node, roads in incident.items():
            if not roads:
                continue
            center = np.array(self.spec.nodes[node], dtype=float)
            opt = options.get(node)
            if opt is not None and opt.type == "roundabout":
                ring = opt.radius or DEFAULT_RING_RADIUS
                width = self.spec.lane_width * 1.5
                radius = ring + width / 2 + 9.0
                self.junctions[node] = Junction(node, center, "roundabout", radius, roads, ring, width)
                continue
            kind = {1: "dead_end", 2: "bend", 3: "T", 4: "4-way"}.get(len(roads), "multi")
            # Roads stop where the widest one's outer lane can turn on a 4 m + half-lane radius.
            half = max(self._half_width(self.spec.road(r)) for r, _ in roads)
            radius = 0.0 if kind == "dead_end" else (opt.radius if opt and opt.radius else half + 4.0)
            if kind == "bend" and self._bend_angle(roads) < np.deg2rad(10):
                radius = 1.0
            self.junctions[node] = Junction(node, center, kind, radius, roads)

    def _half_width(self, road: RoadSpec) -> float:
        return max(road.lanes) * (road.lane_width or self.spec.lane_width)

    def _bend_angle(self, roads: list[tuple[str, bool]]) -> float:
        dirs = [self._departure_heading(self.spec.road(r), at_start) for r, at_start in roads]
        return float(abs(wrap_angle(dirs[0] - dirs[1] - np.pi)))

    def _departure_heading(self, road: RoadSpec, at_start: bool) -> float:
        pts = self._raw_centerline(road)
        a, b = (pts[0], pts[min(3, len(pts) - 1)]) if at_start else (pts[-1], pts[max(-4, -len(pts))])
        return float(np.arctan2(b[1] - a[1], b[0] - a[0]))

    def _build_roads(self) -> None:
        for rs in self.spec.roads:
            full = Polyline(self._raw_centerline(rs))
            r0, r1 = self.junctions[rs.start].radius, self.junctions[rs.end].radius
            if full.length - r0 - r1 < 4.0:
                raise ValueError(
                    f"road {rs.id!r} is too short ({full.length:.1f} m) for the junctions at its ends "
                    f"(clearances {r0:.1f} m and {r1:.1f} m)"
                )
            center = full.trimmed(r0, full.length - r1)
            width = rs.lane_width or self.spec.lane_width
            sidewalk = self.spec.sidewalk_width if rs.sidewalk is None else rs.sidewalk
            road = Road(rs, center, width, sidewalk)
            for i in range(rs.lanes[0]):
                line = center.offset(-(i + 0.5) * width)
                road.forward.append(self._add_lane(f"{rs.id}:f{i}", "road", line, width, rs, lane_number=i))
            for i in range(rs.lanes[1]):
                line = center.offset((i + 0.5) * width).reversed()
                road.backward.append(self._add_lane(f"{rs.id}:b{i}", "road", line, width, rs, lane_number=i))
            self.roads[rs.id] = road

    def _add_lane(
        self,
        key: str,
        kind: Literal["road", "connector", "ring"],
        line: Polyline,
        width: float,
        road: RoadSpec | None = None,
        option: RoadOption = RoadOption.LANEFOLLOW,
        junction: str | None = None,
        lane_number: int = 0,
    ) -> int:
        speed = road.speed_limit_kmh if road is not None else 30.0
        lane = Lane(len(self.lanes), key, kind, line, width, option, speed, road and road.id, junction)
        lane.lane_number = lane_number
        self.lanes.append(lane)
        return lane.index

    def _link(self, a: int, b: int) -> None:
        self.lanes[a].successors.append(b)
        self.lanes[b].predecessors.append(a)

    def _ends(self, junction: Junction) -> tuple[list[tuple[str, list[int]]], list[tuple[str, list[int]]]]:
        """(road id, lanes) entering and leaving the junction."""
        incoming, outgoing = [], []
        for road_id, at_start in junction.roads:
            road = self.roads[road_id]
            inc, out = (road.backward, road.forward) if at_start else (road.forward, road.backward)
            if inc:
                incoming.append((road_id, inc))
            if out:
                outgoing.append((road_id, out))
        return incoming, outgoing

    def _connect_junction(self, junction: Junction) -> None:
        incoming, outgoing = self._ends(junction)
        for in_road, in_lanes in incoming:
            for out_road, out_lanes in outgoing:
                if out_road == in_road:
                    continue  # no U-turns
                for i, a in enumerate(in_lanes):
                    # same-numbered lane; the outermost also feeds the extra lanes of a wider road
                    targets = {min(i, len(out_lanes) - 1)}
                    if i == len(in_lanes) - 1:
                        targets.update(range(i + 1, len(out_lanes)))
                    for j in sorted(targets):
                        self._add_connector(junction, a, out_lanes[j])

    def _add_connector(self, junction: Junction, a: int, b: int, option: RoadOption | None = None) -> int:
        la, lb = self.lanes[a], self.lanes[b]
        p0, h0 = la.centerline.points[-1], float(la.centerline.seg_heading[-1])
        p3, h3 = lb.centerline.points[0], float(lb.centerline.seg_heading[0])
        if option is None:
            turn = float(wrap_angle(h3 - h0))
            if junction.kind == "bend":
                option = RoadOption.LANEFOLLOW
            elif abs(turn) < STRAIGHT_TOLERANCE:
                option = RoadOption.STRAIGHT
            else:
                option = RoadOption.LEFT if turn > 0 else RoadOption.RIGHT
        line = Polyline(bezier_connector(p0, h0, p3, h3))
        key = f"{junction.node}:{la.key}>{lb.key}"
        c = self._add_lane(key, "connector", line, min(la.width, lb.width), None, option, junction.node)
        self.lanes[c].speed_limit_kmh = min(la.speed_limit_kmh, lb.speed_limit_kmh)
        self._link(a, c)
        self._link(c, b)
        return c

    def _connect_roundabout(self, junction: Junction) -> None:
        incoming, outgoing = self._ends(junction)
        c, radius = junction.center, junction.ring_radius
        spread = (self.spec.lane_width + 4.0) / radius
        # Attachment points on the ring: (angle, "entry"/"exit", the road's lanes there).
        points: list[tuple[float, str, list[int]]] = []
        for _, lanes in incoming:
            p = self.lanes[lanes[0]].centerline.points[-1]
            points.append((float(np.arctan2(*(p - c)[::-1])) + spread, "entry", lanes))
        for _, lanes in outgoing:
            p = self.lanes[lanes[0]].centerline.points[0]
            points.append((float(np.arctan2(*(p - c)[::-1])) - spread, "exit", lanes))
        points.sort(key=lambda t: t[0] % (2 * np.pi))
        angles = np.unwrap([a % (2 * np.pi) for a, _, _ in points])
        arcs = []
        for k in range(len(points)):
            a0, a1 = angles[k], angles[(k + 1) % len(points)] + (2 * np.pi if k + 1 == len(points) else 0.0)
            line = Polyline(arc(c, radius, a0, a1))
            key = f"{junction.node}:ring{k}"
            arcs.append(self._add_lane(key, "ring", line, junction.ring_width, junction=junction.node))
        for k, (_, what, lanes) in enumerate(points):
            before, after = arcs[k - 1], arcs[k]
            self._link(before, after)
            for lane in lanes:
                if what == "entry":
                    self._add_connector(junction, lane, after, RoadOption.RIGHT)
                else:
                    self._add_connector(junction, before, lane, RoadOption.RIGHT)

    def _build_explicit(self) -> None:
        """Lanes given point by point (imported towns): a road per non-junction lane road (forward = its
        right-hand driving lanes, innermost first), connectors for the driving lanes of junction roads."""
        index: dict[str, int] = {}
        members: dict[str, list[int]] = {}
        for lr in self.spec.lane_roads:
            drive = [ln for ln in lr.lanes if ln.kind == "driving"]
            if not drive:
                continue
            if lr.junction is not None:
                for ln in drive:
                    line = Polyline(np.array(ln.center))
                    turn = float(wrap_angle(line.seg_heading[-1] - line.seg_heading[0]))
                    option = (
                        RoadOption.STRAIGHT
                        if abs(turn) < STRAIGHT_TOLERANCE
                        else (RoadOption.LEFT if turn > 0 else RoadOption.RIGHT)
                    )
                    key = f"{lr.id}:{ln.id}"
                    c = self._add_lane(
                        key,
                        "connector",
                        line,
                        float(np.mean(ln.width_at_points())),
                        None,
                        option,
                        lr.junction,
                    )
                    self.lanes[c].speed_limit_kmh = lr.speed_limit_kmh
                    index[key] = c
                    members.setdefault(lr.junction, []).append(c)
                continue
            fwd = sorted((ln for ln in drive if ln.id < 0), key=lambda ln: -ln.id)
            bwd = sorted((ln for ln in drive if ln.id > 0), key=lambda ln: ln.id)
            width = float(np.clip(np.mean([np.mean(ln.width_at_points()) for ln in drive]), 2.05, 6.0))
            walks = [float(np.mean(ln.width_at_points())) for ln in lr.lanes if ln.kind == "sidewalk"]
            sidewalk = float(np.clip(np.mean(walks), 0.0, 8.0)) if walks else 0.0
            rs = RoadSpec.model_construct(
                id=lr.id,
                start="",
                end="",
                lanes=(len(fwd), len(bwd)),
                lane_width=width,
                sidewalk=sidewalk,
                via=(),
                speed_limit_kmh=lr.speed_limit_kmh,
            )
            road = Road(rs, Polyline(np.array(lr.line)), width, sidewalk)
            for group, lanes in ((road.forward, fwd), (road.backward, bwd)):
                for n, ln in enumerate(lanes):
                    key = f"{lr.id}:{ln.id}"
                    line = Polyline(np.array(ln.center))
                    index[key] = self._add_lane(
                        key, "road", line, float(np.mean(ln.width_at_points())), rs, lane_number=n
                    )
                    group.append(index[key])
            self.roads[lr.id] = road
        for lr in self.spec.lane_roads:
            for ln in lr.lanes:
                for succ in ln.successors:
                    self._link(index[f"{lr.id}:{ln.id}"], index[succ])
        for jid, lanes in members.items():
            pts = np.vstack([self.lanes[i].centerline.points for i in lanes])
            center = pts.mean(axis=0)
            ends = [
                *(p for i in lanes for p in self.lanes[i].predecessors),
                *(q for i in lanes for q in self.lanes[i].successors),
            ]
            roads = {str(self.lanes[k].road).split(".")[0] for k in ends if self.lanes[k].road is not None}
            kind = {1: "dead_end", 2: "bend", 3: "T", 4: "4-way"}.get(len(roads), "multi")
            radius = float(np.linalg.norm(pts - center, axis=1).max())
            self.junctions[jid] = Junction(jid, center, kind, radius, [])

    # --- queries ---------------------------------------------------------------------------------
    def _index_segments(self) -> None:
        starts, dirs, lens, lane_of, s0 = [], [], [], [], []
        for lane in self.lanes:
            cl = lane.centerline
            starts.append(cl.points[:-1])
            dirs.append(cl.seg_dir)
            lens.append(cl.seg_len)
            lane_of.append(np.full(len(cl.seg_len), lane.index))
            s0.append(cl.s[:-1])
        self._seg_start = np.vstack(starts)
        self._seg_dir = np.vstack(dirs)
        self._seg_len = np.concatenate(lens)
        self._seg_lane = np.concatenate(lane_of)
        self._seg_s0 = np.concatenate(s0)

    def project(self, xy: np.ndarray, heading: float | None = None) -> LanePoint:
        """The nearest lane point to `xy`; with `heading`, lanes pointing the other way are avoided."""
        rel = np.asarray(xy, dtype=float) - self._seg_start
        t = np.clip(np.einsum("ij,ij->i", rel, self._seg_dir), 0.0, self._seg_len)
        cost = np.sum((rel - self._seg_dir * t[:, None]) ** 2, axis=1)
        if heading is not None:
            cos_err = self._seg_dir[:, 0] * np.cos(heading) + self._seg_dir[:, 1] * np.sin(heading)
            cost = cost + 25.0 * (1.0 - cos_err)
        i = int(np.argmin(cost))
        r, u = rel[i], self._seg_dir[i]
        err = 0.0 if heading is None else float(wrap_angle(heading - np.arctan2(u[1], u[0])))
        return LanePoint(
            int(self._seg_lane[i]), float(self._seg_s0[i] + t[i]), float(u[0] * r[1] - u[1] * r[0]), err
        )

    def bounds(self, margin: float = 0.0) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax) of all lane centrelines, grown by `margin`."""
        lo, hi = self._seg_start.min(axis=0) - margin, self._seg_start.max(axis=0) + margin
        return float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])

    def road_lanes(self) -> list[Lane]:
        """Lanes that belong to roads (not junction connectors or rings): where routes start and end."""
        return [lane for lane in self.lanes if lane.kind == "road"]
