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
"""

from __future__ import annotations

from dataclasses import dataclass, field

import networkx as nx
import numpy as np
from shapely import LineString, STRtree

from covlm_mj.towns.opendrive.planview import poly_at, reference_line
from covlm_mj.towns.opendrive.xodr import LaneDef, RoadDef, XodrError, XodrMap

SAMPLE_STEP_M = 0.5
MIN_LANE_M = 1.0
GRADE_SEPARATION_M = 2.5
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
    """All sections of a file and what was dropped on the way (for the import report)."""

    sections: list[Section]
    dropped_roads: dict[str, str]  # road id -> why (grade-separated crossing)
    contracted: int  # short lanes bypassed
    outside: int  # driving lanes outside the kept strongly connected part


def _kind(lane: LaneDef) -> str | None:
    if lane.type in DRIVING_TYPES:
        return "driving"
    if lane.type == "none":
        return None
    return SURFACE_KINDS.get(lane.type, "road")


def _section(road: RoadDef, k: int, where: str) -> Section:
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
    for jid, conns in m.junctions.items():
        for c in conns:
            inc, con = m.roads[c.incoming], m.roads[c.connecting]
            at_end = inc.successor is not None and inc.successor.element_id == jid
            at_start = inc.predecessor is not None and inc.predecessor.element_id == jid
            if not (at_end or at_start):
                raise XodrError(
                    f"{m.path}: junction {jid}: incoming road {inc.id} is not linked to the junction "
                    "(broken link)"
                )
            end = "end" if at_end else "start"
            k_inc = len(inc.sections) - 1 if end == "end" else 0
            k_con = 0 if c.contact == "start" else len(con.sections) - 1
            for a, b in c.lane_links:
                if a not in inc.sections[k_inc].lanes or b not in con.sections[k_con].lanes:
                    bad, road_id = (a, inc.id) if a not in inc.sections[k_inc].lanes else (b, con.id)
                    raise XodrError(
                        f"{m.path}: junction {jid}: road {road_id} lane {bad}: no such lane (broken link)"
                    )
                pairs.append(((inc.id, k_inc, a, end), (con.id, k_con, b, c.contact)))
    return pairs


def _exit(lane: int) -> str:
    return "end" if lane < 0 else "start"


def _graph(m: XodrMap, strips: dict[str, Strip]) -> nx.DiGraph:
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


def lane_map(m: XodrMap) -> LaneMap:
    """Flatten every lane of `m`, build the lane graph and prune it (see the module docstring)."""
    sections = [
        _section(road, k, f"{m.path}: road {road.id}")
        for road in m.roads.values()
        for k in range(len(road.sections))
    ]
    strips = {st.key: st for sec in sections for st in sec.strips}
    dropped = _grade_separated(strips)
    if dropped:
        sections = [sec for sec in sections if sec.road not in dropped]
        strips = {k: st for k, st in strips.items() if st.road not in dropped}
    graph = _graph(m, strips)
    short = [k for k in graph if strips[k].length < MIN_LANE_M]
    for k in short:
        graph.add_edges_from((p, s) for p in graph.predecessors(k) for s in graph.successors(k) if p != s)
        graph.remove_node(k)
    parts = list(nx.strongly_connected_components(graph))
    keep = max(parts, key=lambda c: sum(strips[k].length for k in c)) if parts else set()
    if len(keep) < 2:
        raise XodrError(f"{m.path}: no connected driving lanes (the lane graph has no loop to drive round)")
    outside = 0
    for key, st in strips.items():
        if st.kind == "driving":
            if key in keep:
                st.successors = sorted(s for s in graph.successors(key) if s in keep)
            else:
                st.kind = "road"
                outside += key in graph
    return LaneMap(sections, dropped, len(short), outside)
