"""OpenDRIVE lanes as flat strips and a lane graph: centre lines, widths along s, successors.

Every lane of every lane section becomes a :class:`Strip` (centre line in its direction of travel, width
at each point, the ground height for finding grade-separated crossings). Driving lanes (driving, entry,
exit, on/off ramps) form the lane graph: lane links inside roads and between roads, and junction
connections. Then, in this order:

- **grade-separated crossings** (a bridge over a road, an underpass): the flat world cannot hold two roads
  at one place, so where driving lanes of two roads cross with more than ``GRADE_SEPARATION_M`` between
  their heights, the lower road is dropped (elevation is otherwise ignored: the car and the cameras are
  planar today);
- lanes shorter than ``MIN_LANE_M`` (tiny lane sections) are contracted: their predecessors lead straight
  to their successors; they stay drawn as road surface;
- only the largest strongly connected part of the graph is kept (every lane reachable from every other, as
  routing and traffic assume); driving lanes outside it stay drawn as road surface (kind ``road``).

A road whose lanes cannot be flattened (a geometry that does not evaluate, points beyond 100 km) is
dropped and a lane wider than ``MAX_WIDTH_M`` is not drawn, each recorded in the map's problems; only a
map without a connected pair of driving lanes left raises (one line).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import networkx as nx
import numpy as np
from shapely import LineString, STRtree

from covlm_mj.towns.opendrive import problems as P
from covlm_mj.towns.opendrive.model import LaneDef, RoadDef, XodrError, XodrMap
from covlm_mj.towns.opendrive.planview import poly_at, reference_line
from covlm_mj.towns.opendrive.problems import Problems
from covlm_mj.towns.schema import COORDINATE_LIMIT_M

SAMPLE_STEP_M = 0.5
MIN_LANE_M = 1.0
GRADE_SEPARATION_M = 2.5
MAX_WIDTH_M = 40.0  # the town file's limit on a lane's width
COORDINATE_MARGIN_M = 1_000.0  # roads must keep this far inside the town file's coordinate limit
DRIVING_TYPES = frozenset({"driving", "entry", "exit", "onRamp", "offRamp", "connectingRamp"})
SURFACE_KINDS = {"sidewalk": "sidewalk", "curb": "sidewalk", "shoulder": "shoulder", "median": "median"}
SURFACE_KINDS |= {"parking": "parking"}


@dataclass
class Strip:
    """One lane of one lane section, flattened."""

    key: str  # "<road>.<section>:<lane id>"
    road: str
    section: int
    lane: int
    junction: str | None
    kind: str  # driving | road | shoulder | sidewalk | median | parking
    center: np.ndarray  # (N, 2) in the direction of travel (right lanes along s, left lanes against)
    widths: np.ndarray  # (N,)
    z: np.ndarray  # (N,) ground height (only for crossings)
    speed_kmh: float | None
    successors: list[str] = field(default_factory=list)

    @property
    def length(self) -> float:
        """Centre-line length (m)."""
        return float(np.linalg.norm(np.diff(self.center, axis=0), axis=1).sum())


@dataclass
class Section:
    """A lane section of a road: its offset reference line (along s) and its strips, inner lanes first."""

    id: str  # "<road>.<section>"
    road: str
    junction: str | None
    line: np.ndarray  # (N, 2) the lane-offset reference line (lane 0), along s
    strips: list[Strip]


@dataclass
class LaneMap:
    """All sections of a file and what was dropped on the way (for the import report); `strips` by key,
    `graph` the driving-lane graph before short lanes were contracted, `short` the contracted keys (a
    strip whose kind is still ``driving`` is a lane of the town)."""

    sections: list[Section]
    dropped_roads: dict[str, str]  # road id -> why (grade-separated crossing)
    contracted: int  # short lanes bypassed
    outside: int  # driving lanes outside the kept strongly connected part
    strips: dict[str, Strip] = field(default_factory=dict)
    graph: nx.DiGraph = field(default_factory=nx.DiGraph)
    short: frozenset[str] = frozenset()


def _kind(lane: LaneDef) -> str | None:
    """The town surface kind of an OpenDRIVE lane type (None: not drawn)."""
    if lane.type in DRIVING_TYPES:
        return "driving"
    if lane.type == "none":
        return None
    return SURFACE_KINDS.get(lane.type, "road")


def _section(road: RoadDef, k: int, where: str, pr: Problems) -> Section:
    """Lane section `k` of `road` flattened into strips (lanes wider than MAX_WIDTH_M: not drawn)."""
    sec = road.sections[k]
    s0 = sec.s
    s1 = road.sections[k + 1].s if k + 1 < len(road.sections) else road.length
    n = max(int(np.ceil((s1 - s0) / SAMPLE_STEP_M)), 1)
    s = np.linspace(s0, max(s1, s0 + 1e-6), n + 1)
    xy, hdg = reference_line(road.geometry, s, where)
    normal = np.stack([-np.sin(hdg), np.cos(hdg)], axis=1)
    # records that start exactly at the section's end belong to the next section: take the left limit
    offset = poly_at(road.lane_offsets, np.minimum(s, s1 - 1e-7) if k + 1 < len(road.sections) else s)
    z = poly_at(road.elevation, s)
    line = xy + normal * offset[:, None]
    strips: list[Strip] = []
    for side in (-1, 1):
        inner = offset.copy()
        for lane_id in sorted((i for i in sec.lanes if i * side > 0), key=abs):
            lane = sec.lanes[lane_id]
            if lane.widths:
                width = np.maximum(poly_at(lane.widths, s - s0), 0.0)
                outer = inner + side * width
            else:
                outer = offset + side * np.abs(poly_at(lane.borders, s - s0))
                width = np.abs(outer - inner)
            if not np.isfinite(width).all() or width.max() > MAX_WIDTH_M:
                pr.add(P.LANES, f"road {road.id} lane {lane_id} (section {k}): wider than {MAX_WIDTH_M:g} m")
                width, outer = np.zeros_like(inner), inner.copy()
            kind = _kind(lane)
            if kind is not None and width.max() > 0.05:
                center = xy + normal * ((inner + outer) / 2)[:, None]
                order = slice(None) if side < 0 else slice(None, None, -1)
                key = f"{road.id}.{k}:{lane_id}"
                speed = lane.speed_kmh if lane.speed_kmh is not None else road.speed_kmh
                strips.append(
                    Strip(
                        key,
                        road.id,
                        k,
                        lane_id,
                        road.junction,
                        kind,
                        center[order],
                        width[order],
                        z[order],
                        speed,
                    )
                )
            inner = outer
    return Section(f"{road.id}.{k}", road.id, road.junction, line, strips)


def _ends(m: XodrMap) -> list[tuple[tuple[str, int, int, str], tuple[str, int, int, str]]]:
    """Pairs of touching lane ends ((road, section, lane, 'start'|'end'), ...) from every link."""
    pairs = []
    for road in m.roads.values():
        last = len(road.sections) - 1
        for k, sec in enumerate(road.sections):
            for lane in sec.lanes.values():
                for ids, step in ((lane.successors, 1), (lane.predecessors, -1)):
                    mine = (road.id, k, lane.id, "end" if step > 0 else "start")
                    if 0 <= k + step <= last:
                        for j in ids:
                            pairs.append((mine, (road.id, k + step, j, "start" if step > 0 else "end")))
                        continue
                    link = road.successor if step > 0 else road.predecessor
                    if link is None or link.element_type != "road":
                        continue
                    other = m.roads[link.element_id]
                    k2 = 0 if link.contact == "start" else len(other.sections) - 1
                    for j in ids:
                        pairs.append((mine, (other.id, k2, j, link.contact)))
    for conns in m.junctions.values():
        for c in conns:  # repaired: each has its incoming end and lane links to existing lanes
            inc, con = m.roads[c.incoming], m.roads[c.connecting]
            end = c.incoming_end or "end"
            k_inc = len(inc.sections) - 1 if end == "end" else 0
            k_con = 0 if c.contact == "start" else len(con.sections) - 1
            for a, b in c.lane_links:
                pairs.append(((inc.id, k_inc, a, end), (con.id, k_con, b, c.contact)))
    return pairs


def _exit(lane: int) -> str:
    """The end of its section where a lane is left: right lanes (id < 0) travel along s."""
    return "end" if lane < 0 else "start"


def _graph(m: XodrMap, strips: dict[str, Strip]) -> nx.DiGraph:
    """The driving-lane graph: an edge where one lane's exit touches another's entry."""
    graph = nx.DiGraph()
    graph.add_nodes_from(k for k, st in strips.items() if st.kind == "driving")
    for a, b in _ends(m):
        ka, kb = f"{a[0]}.{a[1]}:{a[2]}", f"{b[0]}.{b[1]}:{b[2]}"
        if ka not in graph or kb not in graph:
            continue
        if a[3] == _exit(a[2]) and b[3] != _exit(b[2]):
            graph.add_edge(ka, kb)
        if b[3] == _exit(b[2]) and a[3] != _exit(a[2]):
            graph.add_edge(kb, ka)
    return graph


def _grade_separated(strips: dict[str, Strip]) -> dict[str, str]:
    """Lower roads of driving lanes that cross others more than GRADE_SEPARATION_M apart in height."""
    keys = [k for k, st in strips.items() if st.kind == "driving" and len(st.center) >= 2]
    if not keys:
        return {}
    lines = [LineString(strips[k].center) for k in keys]
    tree = STRtree(lines)
    dropped: dict[str, str] = {}
    for i, j in zip(*tree.query(lines, predicate="intersects"), strict=True):
        a, b = strips[keys[i]], strips[keys[j]]
        if i >= j or a.road == b.road or a.road in dropped or b.road in dropped:
            continue
        hit = lines[i].intersection(lines[j])
        if hit.is_empty:
            continue
        p = np.asarray(hit.representative_point().coords[0])
        za = a.z[int(np.argmin(np.linalg.norm(a.center - p, axis=1)))]
        zb = b.z[int(np.argmin(np.linalg.norm(b.center - p, axis=1)))]
        if abs(za - zb) > GRADE_SEPARATION_M:
            low, high = (a, b) if za < zb else (b, a)
            dropped[low.road] = (
                f"passes {abs(za - zb):.1f} m under road {high.road} near [{p[0]:.0f}, {p[1]:.0f}]"
            )
    return dropped


def _road_sections(road: RoadDef, pr: Problems) -> list[Section]:
    """Every lane section of `road` flattened; [] (the road dropped, recorded) where it cannot be."""
    limit = COORDINATE_LIMIT_M - COORDINATE_MARGIN_M
    try:
        with np.errstate(all="ignore"):
            out = [_section(road, k, f"road {road.id}", pr) for k in range(len(road.sections))]
    except (XodrError, ValueError, FloatingPointError, MemoryError) as err:
        pr.add(P.ROADS, f"road {road.id}: its geometry does not evaluate ({err})")
        return []
    points = [sec.line for sec in out] + [st.center for sec in out for st in sec.strips]
    if not all(np.isfinite(p).all() and np.abs(p).max() < limit for p in points):
        pr.add(P.ROADS, f"road {road.id}: its geometry is not finite or lies beyond {limit / 1000:g} km")
        return []
    return out


def lane_map(m: XodrMap) -> LaneMap:
    """Flatten every lane of `m`, build the lane graph and prune it (see the module docstring)."""
    sections = [sec for road in m.roads.values() for sec in _road_sections(road, m.problems)]
    strips = {st.key: st for sec in sections for st in sec.strips}
    dropped = _grade_separated(strips)
    if dropped:
        sections = [sec for sec in sections if sec.road not in dropped]
        strips = {k: st for k, st in strips.items() if st.road not in dropped}
    graph = _graph(m, strips)
    full = graph.copy()
    short = [k for k in graph if strips[k].length < MIN_LANE_M]
    for k in short:
        graph.add_edges_from((p, s) for p in graph.predecessors(k) for s in graph.successors(k) if p != s)
        graph.remove_node(k)
    parts = list(nx.strongly_connected_components(graph))
    keep = max(parts, key=lambda c: sum(strips[k].length for k in c)) if parts else set()
    if len(keep) < 2:
        raise XodrError(
            f"{m.path}: no drivable network: no connected driving lanes (the lane graph has no loop to "
            f"drive round){m.problems.summary()}"
        )
    outside = 0
    for key, st in strips.items():
        if st.kind == "driving":
            if key in keep:
                st.successors = sorted(s for s in graph.successors(key) if s in keep)
            else:
                st.kind = "road"
                outside += key in graph
    return LaneMap(sections, dropped, len(short), outside, strips, full, frozenset(short))
