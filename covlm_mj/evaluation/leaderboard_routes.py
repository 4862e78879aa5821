"""CARLA leaderboard route files (`.xml`) as eval routes: read, map onto an imported town, plan.

Formats: leaderboard 1.0 `<routes><route id town><waypoint x y z pitch roll yaw/>...</route></routes>` and
leaderboard 2.0 `<route id town><waypoints><position x y z/>...</waypoints><scenarios>...</scenarios>`
(its scenarios are not run: a LeaderboardRoutesWarning says so). A file may hold routes of several towns
and of both formats. Coordinates are CARLA world coordinates: CARLA flips OpenDRIVE's y axis (world
y = -OpenDRIVE y, world yaw = -OpenDRIVE heading, in degrees), while `covlm towns import` keeps
OpenDRIVE's x, y; the xodr headers of CARLA's Town01-Town10HD carry no offset. Town02: CARLA's spawn
points lie at x in [-8, 194], y in [105, 307], our lanes at x in [-7.5, 193.7], y in [-306.6, -105.4].
Z, pitch and roll are ignored (the simulator is planar).

Each waypoint is mapped to the driving lanes within `OFF_NETWORK_M` of it (beyond the lane's half width),
those heading within 90 degrees of its yaw where it has one; the lane of every waypoint is then chosen so
that the whole route, planned leg by leg between consecutive waypoints with the town's RoutePlanner, is
shortest (so a waypoint between two opposite lanes takes the one the route can drive on). A waypoint off
the network, or one that no lane of the previous waypoint reaches, is one error naming the route id, the
waypoint's index and its coordinates.
"""

from __future__ import annotations

import math
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import networkx as nx
import numpy as np

from covlm_mj.evaluation.routes import ROUTES_SEED, EvalRoute, EvalRoutesError, EvalRouteSet
from covlm_mj.towns.registry import Town, available_towns, load_town
from covlm_mj.towns.routing import Route

OFF_NETWORK_M = 3.0  # a waypoint farther than this outside every driving lane lies off the network
MAX_CANDIDATES = 8  # lanes considered per waypoint (nearest first)
UNARY_WEIGHT = 10.0  # metres of route a metre of waypoint-to-lane distance is worth, to break ties
SAME_POINT_M = 0.5  # consecutive waypoints this close on one lane are one point (no loop around the block)


class LeaderboardRoutesWarning(UserWarning):
    """A leaderboard route file holds something this testbed does not run (its scenarios)."""


@dataclass(frozen=True)
class Waypoint:
    """One waypoint as the file gives it: CARLA world x, y (m) and yaw (degrees) when given."""

    x: float
    y: float
    yaw: float | None

    @property
    def where(self) -> str:
        """The waypoint's coordinates as error messages name them."""
        yaw = "" if self.yaw is None else f", yaw={self.yaw:g}"
        return f"(x={self.x:g}, y={self.y:g}{yaw})"

    def network(self) -> tuple[np.ndarray, float | None]:
        """The point and heading (rad) in the imported town's frame: y and yaw flipped."""
        heading = None if self.yaw is None else -math.radians(self.yaw)
        return np.array([self.x, -self.y]), heading


@dataclass(frozen=True)
class LeaderboardRoute:
    """One `<route>` of a file: id, CARLA town name, waypoints, format ("1.0" or "2.0")."""

    id: str
    town: str
    waypoints: tuple[Waypoint, ...]
    format: str
    scenarios: int = 0


def is_leaderboard_file(path: Path | str) -> bool:
    """Whether `path` names a leaderboard route file (by its `.xml` suffix)."""
    return Path(path).suffix.lower() == ".xml"


def imported_town(carla_town: str) -> str | None:
    """The imported town of a CARLA town name (Town02 -> carla_town02, Town10HD_Opt -> carla_town10hd,
    any case), or None when no such town is imported."""
    key = carla_town.strip().lower()
    key = key.removesuffix("_opt")
    name = f"carla_{key}"
    return name if name in available_towns() else None


def _known_towns() -> str:
    """The CARLA names of the imported towns, for error messages."""
    names = [n.removeprefix("carla_") for n in available_towns() if n.startswith("carla_")]
    return ", ".join("Town" + n.removeprefix("town").upper() for n in names)


def _float(element: ET.Element, key: str, where: str, required: bool = True) -> float | None:
    """An attribute as a float (None when absent and not required); else one error naming it."""
    text = element.get(key)
    if text is None:
        if required:
            raise EvalRoutesError(f"{where}: no {key} attribute")
        return None
    try:
        return float(text)
    except ValueError:
        raise EvalRoutesError(f"{where}: {key}={text!r} is not a number") from None


def _route(element: ET.Element, k: int, source: str) -> LeaderboardRoute:
    """One `<route>` element, either format."""
    rid = element.get("id", str(k))
    where = f"{source}: route {rid}"
    town = element.get("town")
    if not town:
        raise EvalRoutesError(f"{where}: no town attribute")
    block = element.find("waypoints")
    points = list(block.iter("position")) if block is not None else list(element.findall("waypoint"))
    fmt = "2.0" if block is not None else "1.0"
    if len(points) < 2:
        raise EvalRoutesError(f"{where}: {len(points)} waypoint(s), a route needs at least 2")
    waypoints = []
    for j, p in enumerate(points):
        at = f"{where}: waypoint {j}"
        x, y = _float(p, "x", at), _float(p, "y", at)
        assert x is not None and y is not None
        waypoints.append(Waypoint(x, y, _float(p, "yaw", at, required=False)))
    scenarios = element.find("scenarios")
    return LeaderboardRoute(rid, town, tuple(waypoints), fmt, 0 if scenarios is None else len(scenarios))


@lru_cache(maxsize=8)
def _read(path: Path, mtime: float) -> tuple[LeaderboardRoute, ...]:
    """The routes of a file (cached per file version)."""
    try:
        root = ET.parse(path).getroot()
    except OSError as err:
        raise EvalRoutesError(f"{path}: cannot read leaderboard routes ({err.strerror})") from None
    except ET.ParseError as err:
        raise EvalRoutesError(f"{path}: not valid XML ({err})") from None
    elements = [root] if root.tag == "route" else root.findall("route")
    if root.tag not in ("routes", "route") or not elements:
        raise EvalRoutesError(f"{path}: expected <routes> with <route> elements, got <{root.tag}>")
    routes = tuple(_route(e, k, str(path)) for k, e in enumerate(elements))
    ids = [r.id for r in routes]
    if len(set(ids)) != len(ids):
        raise EvalRoutesError(f"{path}: route id {next(i for i in ids if ids.count(i) > 1)!r} given twice")
    return routes


def read_leaderboard_routes(path: Path | str) -> tuple[LeaderboardRoute, ...]:
    """Every route of a leaderboard route file, in file order."""
    path = Path(path)
    if not path.is_file():
        raise EvalRoutesError(f"{path}: no such leaderboard route file")
    return _read(path, path.stat().st_mtime)


def leaderboard_towns(path: Path | str) -> list[str]:
    """The imported towns of a file's routes, in order of first use; a route of a town that is not imported
    is one error naming the route and the towns there are."""
    out: list[str] = []
    for route in read_leaderboard_routes(path):
        name = imported_town(route.town)
        if name is None:
            raise EvalRoutesError(
                f"{path}: route {route.id}: town {route.town!r} is not an imported town "
                f"(imported: {_known_towns()})"
            )
        if name not in out:
            out.append(name)
    return out


@dataclass(frozen=True)
class _Candidate:
    """A lane point a waypoint may stand for: lane index, arc length, distance to the waypoint (m)."""

    lane: int
    s: float
    dist: float


def _candidates(town: Town, wp: Waypoint, where: str) -> list[_Candidate]:
    """The lanes near a waypoint (heading its way when it has a yaw), nearest first; else one error."""
    xy, heading = wp.network()
    near, nearest = [], math.inf
    for lane in town.network.lanes:
        proj = lane.centerline.project(xy)
        dist = float(np.linalg.norm(lane.centerline.point_at(proj.s) - xy))
        nearest = min(nearest, dist - lane.width / 2)
        if dist - lane.width / 2 > OFF_NETWORK_M:
            continue
        if heading is not None and math.cos(heading - proj.heading) < 0.0:
            continue
        near.append(_Candidate(lane.index, proj.s, dist))
    if not near:
        if nearest > OFF_NETWORK_M:
            raise EvalRoutesError(
                f"{where} {wp.where} lies off the road network of {town.name}: {nearest:.1f} m outside "
                f"the nearest driving lane (at most {OFF_NETWORK_M:g} m)"
            )
        raise EvalRoutesError(f"{where} {wp.where}: no driving lane near it heads its way in {town.name}")
    return sorted(near, key=lambda c: c.dist)[:MAX_CANDIDATES]


def _leg_length(town: Town, a: _Candidate, b: _Candidate, reach: Callable[[int], dict[int, float]]) -> float:
    """Length (m) of the planner's route from lane point `a` to `b` (`reach(lane)`: the planner graph's
    distances from that lane's start); inf when none joins them."""
    if a.lane == b.lane and b.s >= a.s - SAME_POINT_M:
        return max(b.s - a.s, 0.0)
    if a.lane != b.lane:
        d = reach(a.lane).get(b.lane)
        return math.inf if d is None else d - a.s + b.s
    lane = town.network.lanes[a.lane]  # the goal is behind the start on one lane: round the block
    around = [d for n in lane.successors if (d := reach(n).get(a.lane)) is not None]
    return lane.length - a.s + min(around) + b.s if around else math.inf


def map_route(town: Town, route: LeaderboardRoute, source: str = "") -> Route:
    """One route through all its waypoints on `town`'s lanes: the lane of each waypoint chosen so that the
    planned route is shortest; a waypoint off the network or unreachable is one error."""
    where = f"{source + ': ' if source else ''}route {route.id}"
    options = [_candidates(town, wp, f"{where}: waypoint {j}") for j, wp in enumerate(route.waypoints)]
    cache: dict[int, dict[int, float]] = {}

    def reach(lane: int) -> dict[int, float]:
        if lane not in cache:
            cache[lane] = nx.single_source_dijkstra_path_length(town.planner.graph, lane)
        return cache[lane]

    cost = [np.array([UNARY_WEIGHT * c.dist for c in options[0]])]
    back: list[np.ndarray] = []
    for j in range(1, len(options)):
        legs = np.array([[_leg_length(town, a, b, reach) for b in options[j]] for a in options[j - 1]])
        total = cost[-1][:, None] + legs
        if not np.isfinite(total).any():
            prev = route.waypoints[j - 1]
            raise EvalRoutesError(
                f"{where}: waypoint {j} {route.waypoints[j].where} cannot be reached from waypoint {j - 1} "
                f"{prev.where} on the lanes of {town.name}"
            )
        back.append(np.argmin(total, axis=0))
        cost.append(total.min(axis=0) + np.array([UNARY_WEIGHT * c.dist for c in options[j]]))
    picks = [int(np.argmin(cost[-1]))]
    for choice in reversed(back):
        picks.append(int(choice[picks[-1]]))
    points = [options[j][k] for j, k in enumerate(reversed(picks))]
    return _join(town, points)


def _join(town: Town, points: list[_Candidate]) -> Route:
    """The planner's legs between consecutive lane points, joined into one route."""
    path: list[int] = []
    for a, b in zip(points, points[1:], strict=False):
        if a.lane == b.lane and abs(b.s - a.s) < SAME_POINT_M:
            legs: tuple[int, ...] = (a.lane,)
        else:
            legs = town.planner.plan((a.lane, a.s), (b.lane, b.s)).lane_path
        path += list(legs[1:] if path and path[-1] == legs[0] else legs)
    return town.planner.route_through(path, points[0].s, points[-1].s)


def load_leaderboard_routes(town: str | Town, path: Path | str) -> EvalRouteSet:
    """The routes of `town` in a leaderboard file as an eval-route set (seeds 10**6 + k, each route's id
    as its name); a file without a route of the town is an error naming the towns it has."""
    loaded = town if isinstance(town, Town) else load_town(town)
    path = Path(path)
    towns = leaderboard_towns(path)
    mine = [r for r in read_leaderboard_routes(path) if imported_town(r.town) == loaded.name]
    if not mine:
        raise EvalRoutesError(f"{path}: no route of {loaded.name} (its routes are of {', '.join(towns)})")
    with_scenarios = sum(r.scenarios > 0 for r in mine)
    if with_scenarios:  # the same message for every model evaluated: `covlm eval` shows it once
        warnings.warn(
            f"{path}: the scenarios of {with_scenarios} route(s) of {loaded.name} are not run (only the "
            "routes are driven)",
            LeaderboardRoutesWarning,
            stacklevel=2,
        )
    lanes = loaded.network.lanes
    entries = []
    for k, r in enumerate(mine):
        planned = map_route(loaded, r, str(path))
        ends = [(lanes[int(planned.lanes[i])].key, _s_on_lane(loaded, planned, i)) for i in (0, -1)]
        entries.append(
            EvalRoute(k, planned, ends[0], ends[1], planned.length, None, None, ROUTES_SEED + k, r.id)
        )
    formats = "+".join(sorted({r.format for r in mine}))
    return EvalRouteSet(loaded.name, 0, path, tuple(entries), None, formats)


def _s_on_lane(town: Town, route: Route, i: int) -> float:
    """Arc length on its own lane of the route's waypoint `i`."""
    lane = town.network.lanes[int(route.lanes[i])]
    return round(float(lane.centerline.project(route.waypoints[i]).s), 3)


def file_towns(routes: object) -> list[str]:
    """The imported towns of the leaderboard files among `routes` (a path or a list of paths), in order."""
    paths = [routes] if isinstance(routes, (str, Path)) else routes if isinstance(routes, Sequence) else []
    out: list[str] = []
    for path in paths:
        if isinstance(path, (str, Path)) and is_leaderboard_file(path):
            out += [t for t in leaderboard_towns(path) if t not in out]
    return out
