"""Global route planning on the lane graph: shortest paths, dense waypoints with road options."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import networkx as nx
import numpy as np

from covlm_mj.towns.geometry import Polyline, wrap_angle
from covlm_mj.towns.network import RoadNetwork, RoadOption

WAYPOINT_SPACING = 2.0
SHORT_LANE_M = 3.0  # a lane this short may be one straight segment even on a bend


class NoRouteError(ValueError):
    """No route joins the requested points, or none of the requested length exists."""


@dataclass(frozen=True)
class Route:
    """A planned route: waypoints every ~2 m with heading, road option and lane per waypoint."""

    waypoints: np.ndarray  # (N, 2)
    headings: np.ndarray  # (N,)
    options: np.ndarray  # (N,) RoadOption values
    lanes: np.ndarray  # (N,) lane index per waypoint
    s: np.ndarray  # (N,) arc length along the route
    lane_path: tuple[int, ...]
    next_maneuver: np.ndarray  # (N,) index of the next waypoint whose option is not LANEFOLLOW, or N

    @property
    def length(self) -> float:
        """Route length (m)."""
        return float(self.s[-1])

    def maneuver_ahead(self, index: int) -> tuple[RoadOption, float]:
        """The next junction maneuver from waypoint `index` and its distance (m); LANEFOLLOW if none left."""
        j = int(self.next_maneuver[min(index, len(self.s) - 1)])
        if j >= len(self.s):
            return RoadOption.LANEFOLLOW, float(self.length - self.s[index])
        return RoadOption(int(self.options[j])), float(self.s[j] - self.s[index])

    def turn_ahead(self, index: int) -> tuple[float, float]:
        """What is left of the next maneuver from waypoint `index`: its length (m) and its heading change
        (degrees, + left), measured from its start or from `index` once inside it; (0, 0) if none."""
        index = min(index, len(self.s) - 1)
        j = int(self.next_maneuver[index])
        if j >= len(self.s):
            return 0.0, 0.0
        start = max(index, j)
        others = np.flatnonzero(self.options[start:] != self.options[j])
        end = start + int(others[0]) if len(others) else len(self.s) - 1
        turn = wrap_angle(float(self.headings[end] - self.headings[start]))
        return float(self.s[end] - self.s[start]), float(np.degrees(turn))


def narrowed_lanes(network: RoadNetwork) -> frozenset[int]:
    """Lanes that a construction zone narrows (the outermost lane of its direction): no route starts or
    ends on them, since cones stand inside the lane there."""
    out = set()
    for zone in network.spec.construction_zones:
        road = network.roads[zone.road]
        group = road.forward if zone.direction == "forward" else road.backward
        if group:
            out.add(group[-1])
    return frozenset(out)


@lru_cache(maxsize=16)
def roundabout_lanes(network: RoadNetwork, max_radius: float = 60.0) -> frozenset[int]:
    """The lanes of roundabouts: the lanes of `roundabout` junctions, plus every ring of lanes that curve
    one way at a radius under `max_radius` (or are too short to tell) and close on themselves around one
    centre, which is how an imported town (OpenDRIVE) draws a roundabout: a ring of roads and junctions."""
    out = {
        ln.index
        for ln in network.lanes
        if ln.junction and network.junctions[ln.junction].kind == "roundabout"
    }
    for sign in (1.0, -1.0):
        graph = nx.DiGraph()
        for lane in network.lanes:
            line = lane.centerline
            turn = sign * float(np.sum(wrap_angle(np.diff(line.seg_heading))))
            if turn >= 0 and (turn / line.length > 1.0 / max_radius or line.length < SHORT_LANE_M):
                graph.add_edges_from((lane.index, k) for k in lane.successors)
        for ring in nx.strongly_connected_components(graph):
            pts = np.vstack([network.lanes[k].centerline.points for k in ring])
            radius = np.linalg.norm(pts - pts.mean(axis=0), axis=1)
            if len(ring) >= 3 and radius.mean() < max_radius and radius.std() < 0.15 * radius.mean():
                out |= ring
    return frozenset(out)


def junctions_crossed(network: RoadNetwork, route: Route) -> list[tuple[str, RoadOption]]:
    """The junctions a route drives through, in order, each with the maneuver taken there (bends and
    dead ends are no junctions)."""
    out: list[tuple[str, RoadOption]] = []
    for k in route.lane_path:
        lane = network.lanes[k]
        if lane.junction is None or network.junctions[lane.junction].kind in ("bend", "dead_end"):
            continue
        if not out or out[-1][0] != lane.junction:
            out.append((lane.junction, RoadOption(int(lane.option))))
    return out


class RoutePlanner:
    """Shortest routes between lane points on a network's lane-connectivity graph."""

    def __init__(self, network: RoadNetwork):
        self.network = network
        self.graph = nx.DiGraph()
        for lane in network.lanes:
            self.graph.add_node(lane.index)
            for nxt in lane.successors:
                self.graph.add_edge(lane.index, nxt, weight=lane.length)

    def plan(self, start: tuple[int, float], goal: tuple[int, float]) -> Route:
        """The shortest route from (lane, s) `start` to (lane, s) `goal`."""
        (a, sa), (b, sb) = start, goal
        if a == b and sb > sa:
            return self._route([a], sa, sb)
        try:
            path = nx.dijkstra_path(self.graph, a, b)
        except nx.NetworkXNoPath:
            raise NoRouteError(f"no route from lane {a} to lane {b}") from None
        if len(path) == 1:  # same lane, goal behind the start: go round
            paths = [nx.dijkstra_path(self.graph, n, b) for n in self.network.lanes[a].successors]
            if not paths:
                raise NoRouteError(f"no route from lane {a} back to itself")
            path = [a, *min(paths, key=lambda p: sum(self.network.lanes[i].length for i in p))]
        return self._route(path, sa, sb)

    def route_through(self, lane_path: Sequence[int], s_start: float, s_goal: float) -> Route:
        """The route along `lane_path` (each lane a successor of the one before it) from arc length
        `s_start` on its first lane to `s_goal` on its last: for callers that choose the lanes themselves
        (e.g. a leaderboard route's legs joined); a path the lane graph does not join is a NoRouteError."""
        path = [int(k) for k in lane_path]
        if not path:
            raise NoRouteError("an empty lane path is no route")
        lanes = self.network.lanes
        for k in path:
            if not 0 <= k < len(lanes):
                raise NoRouteError(f"lane {k} is not a lane of this network ({len(lanes)} lanes)")
        for a, b in zip(path, path[1:], strict=False):
            if not self.graph.has_edge(a, b):
                raise NoRouteError(f"lane {b} does not follow lane {a}")
        for s, k in ((s_start, path[0]), (s_goal, path[-1])):
            if not 0.0 <= s <= lanes[k].length + 1e-6:
                raise NoRouteError(f"s={s:g} lies outside lane {k} (0 to {lanes[k].length:g} m)")
        if len(path) == 1 and s_goal <= s_start:
            raise NoRouteError(f"on one lane the goal (s={s_goal:g}) must lie past the start (s={s_start:g})")
        return self._route(path, s_start, s_goal)

    def _route(self, path: list[int], s_start: float, s_goal: float) -> Route:
        """The route along `path` from `s_start` to `s_goal`, unchecked (`route_through` checks)."""
        lanes = self.network.lanes
        pieces, owners = [], []
        for k, idx in enumerate(path):
            line = lanes[idx].centerline
            lo = s_start if k == 0 else 0.0
            hi = s_goal if k == len(path) - 1 else line.length
            if hi - lo < 1e-3:
                continue
            pts = line.trimmed(lo, hi).points
            pieces.append(pts if not pieces else pts[1:])
            owners.append(np.full(len(pieces[-1]), idx))
        dense = np.vstack(pieces)
        owner = np.concatenate(owners)
        keep = np.r_[True, np.linalg.norm(np.diff(dense, axis=0), axis=1) > 1e-6]
        dense, owner = dense[keep], owner[keep]
        poly = Polyline(dense)
        s = poly.sample(WAYPOINT_SPACING)
        waypoints = poly.point_at(s)
        seg = np.clip(np.searchsorted(poly.s, s, side="right") - 1, 0, len(poly.seg_len) - 1)
        lane_ids = owner[seg + 1]
        options = np.array([int(lanes[i].option) for i in lane_ids], dtype=np.int8)
        return Route(
            waypoints, poly.heading_at(s), options, lane_ids, s, tuple(path), _next_maneuver(options)
        )

    def random_route(
        self, rng: np.random.Generator, min_length: float = 150.0, max_length: float = 400.0
    ) -> Route:
        """A seeded random route of length in [min_length, max_length], starting and ending on roads."""
        if not 0 < min_length <= max_length:
            raise ValueError(
                f"route lengths must satisfy 0 < min <= max, got min={min_length}, max={max_length}"
            )
        narrowed = narrowed_lanes(self.network)
        road_lanes = [lane for lane in self.network.road_lanes() if lane.index not in narrowed]
        weights = np.array([lane.length for lane in road_lanes])
        for _ in range(100):
            start = road_lanes[int(rng.choice(len(road_lanes), p=weights / weights.sum()))]
            s0 = float(rng.uniform(0.0, max(start.length - 8.0, 0.0)))
            goal = self._pick_goal(rng, start.index, s0, min_length, max_length)
            if goal is not None:
                return self.plan((start.index, s0), goal)
        raise NoRouteError(f"no route between {min_length} and {max_length} m in this town")

    def _pick_goal(
        self, rng: np.random.Generator, start: int, s0: float, lo: float, hi: float
    ) -> tuple[int, float] | None:
        lanes = self.network.lanes
        dist = nx.single_source_dijkstra_path_length(self.graph, start, cutoff=hi + s0 + lanes[start].length)
        candidates = []
        narrowed = narrowed_lanes(self.network)
        for idx, d in dist.items():
            if lanes[idx].kind != "road" or idx in narrowed:
                continue
            begin = d - s0 if idx != start else -s0
            a, b = max(lo, begin + 1.0), min(hi, begin + lanes[idx].length - 1.0)
            if idx == start:
                a, b = max(a, 0.0), min(b, lanes[idx].length - s0 - 1.0)
            if b > a:
                candidates.append((idx, begin, a, b))
        if not candidates:
            return None
        spans = np.array([b - a for _, _, a, b in candidates])
        idx, begin, a, b = candidates[int(rng.choice(len(candidates), p=spans / spans.sum()))]
        return idx, float(rng.uniform(a, b) - begin)


def _next_maneuver(options: np.ndarray) -> np.ndarray:
    """For each waypoint, the index of the first waypoint at or after it whose option is a maneuver."""
    n = len(options)
    is_maneuver = options != RoadOption.LANEFOLLOW
    idx = np.where(is_maneuver, np.arange(n), n)
    return np.minimum.accumulate(idx[::-1])[::-1]
