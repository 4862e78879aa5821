"""Scenarios tied to the route: oncoming traffic at a left turn, the construction zone, a random pick."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import networkx as nx
import numpy as np

from covlm_mj.semantics import SemanticClass
from covlm_mj.sim.road_users import RoadUsers
from covlm_mj.sim.scenarios.arrival import TimedArrival
from covlm_mj.sim.scenarios.base import (
    SCENARIOS,
    CriticalObject,
    Run,
    Scenario,
    goal_after,
    make_scenario,
    register_scenario,
    route_runs,
)
from covlm_mj.sim.world import World
from covlm_mj.towns.geometry import wrap_angle
from covlm_mj.towns.network import RoadNetwork, RoadOption
from covlm_mj.towns.registry import Town
from covlm_mj.towns.routing import NoRouteError, Route, RoutePlanner


def _oncoming(network: RoadNetwork, connector: int) -> tuple[int, int] | None:
    """For a LEFT connector: (road lane, STRAIGHT connector) of the innermost opposite approach, or None."""
    c = network.lanes[connector]
    h = float(c.centerline.heading_at(0.0))
    best = None
    for lane in network.lanes:
        if lane.kind != "road" or not lane.successors or connector in lane.successors:
            continue
        ends = float(lane.centerline.heading_at(lane.length))
        for nxt in lane.successors:
            x = network.lanes[nxt]
            if x.junction == c.junction and x.option == RoadOption.STRAIGHT:
                if abs(float(wrap_angle(ends - h - np.pi))) < np.deg2rad(35):
                    if best is None or lane.lane_number < network.lanes[best[0]].lane_number:
                        best = (lane.index, nxt)
    return best


@register_scenario("oncoming_turn")
@dataclass(eq=False)
class OncomingTurn(TimedArrival):
    """Where the route turns LEFT at a junction with an opposite approach, a car is spawned on that approach
    (innermost lane) when the ego is `arm_m` from the junction, going straight, its desired speed set every
    step so that it reaches the junction when the ego's current speed would bring the ego there."""

    min_distance_m: float = 30.0  # the turn must start at least this far along the route

    def possible(self, town: Town) -> bool:
        net = town.network
        return any(
            ln.option == RoadOption.LEFT and _oncoming(net, ln.index)
            for ln in net.lanes
            if ln.kind == "connector"
        )

    def _turn(self, network: RoadNetwork, runs: list[Run]) -> tuple[int, tuple[int, int]] | None:
        """(index in runs, oncoming (lane, straight connector)) of the first suitable LEFT turn, or None."""
        for k, run in enumerate(runs[:-1]):
            if network.lanes[run.lane].option == RoadOption.LEFT and run.off >= self.min_distance_m:
                opp = _oncoming(network, run.lane)
                if opp is not None:
                    return k, opp
        return None

    def plan_route(self, town: Town, rng: np.random.Generator) -> Route | None:
        for _ in range(self.plan_tries):
            try:
                route = town.planner.random_route(rng, *self.route_length_m)
            except NoRouteError:
                return None
            if self._turn(town.network, route_runs(route, town.network)) is not None:
                return route
        return None

    def _setup(self, rng: np.random.Generator) -> bool:
        self._draw(rng)
        found = self._turn(self.net, self.runs)
        if found is None or self.tm.pool == 0:
            return False
        k, (approach, straight) = found
        self._arm(approach, straight, self.runs[k].off, self.runs[k + 1].off)
        return True

    def critical_objects(self) -> list[CriticalObject]:
        if not self._active or self.phase not in (1, 2):
            return []
        return [self._vehicle_object("oncoming", self.slot)]


@lru_cache(maxsize=8)
def _through_planner(network: RoadNetwork, lane: int) -> RoutePlanner:
    """A route planner whose shortest routes take `lane` rather than its parallel lanes."""
    planner = RoutePlanner(network)
    road = network.roads[network.lanes[lane].road]
    for other in road.forward if lane in road.forward else road.backward:
        for u in network.lanes[other].predecessors if other != lane else ():
            planner.graph[u][other]["weight"] += 1e4
    return planner


@register_scenario("construction")
@dataclass(eq=False)
class Construction(Scenario):
    """Through a town's construction zone: plan_route passes the narrowed (outermost) lane; the cones and
    barriers (the model's class-9 colliders in that lane) within `horizon_m` ahead are reported, nearest
    first. Active only when the route passes the zone."""

    approach_m: tuple[float, float] = (40.0, 120.0)  # route distance before the zone
    exit_m: tuple[float, float] = (40.0, 200.0)  # route distance after it
    horizon_m: float = 40.0
    max_objects: int = 8

    def possible(self, town: Town) -> bool:
        return bool(town.spec.construction_zones)

    def _zones(self, network: RoadNetwork) -> list[tuple[int, float, float]]:
        """(narrowed lane, lane s at the zone's start, at its end) per zone."""
        out = []
        for z in network.spec.construction_zones:
            road = network.roads[z.road]
            group = road.forward if z.direction == "forward" else road.backward
            if group:
                cl = network.lanes[group[-1]].centerline
                a, b = (cl.project(road.centerline.point_at(s)).s for s in (z.start, z.end))
                out.append((group[-1], min(a, b), max(a, b)))
        return out

    def plan_route(self, town: Town, rng: np.random.Generator) -> Route | None:
        zones, lanes = self._zones(town.network), town.network.lanes
        if not zones:
            return None
        lane, z0, z1 = zones[int(rng.integers(len(zones)))]
        lo, hi = self.approach_m
        back = nx.single_source_dijkstra_path_length(
            town.planner.graph.reverse(copy=False), lane, cutoff=hi + 200
        )
        cand = []
        for idx, d in back.items():  # d: from the start of idx to the start of the zone lane
            a, b = max(d + z0 - hi, 0.0), min(d + z0 - lo, lanes[idx].length - 2.0)
            if lanes[idx].kind == "road" and b > a:
                cand.append((idx, a, b))
        if not cand:
            return None
        span = np.array([c[2] - c[1] for c in cand])
        start, a, b = cand[int(rng.choice(len(cand), p=span / span.sum()))]
        s0 = float(rng.uniform(a, b))
        goal = goal_after(town, rng, lane, z1, *self.exit_m) or (lane, lanes[lane].length - 1.0)
        route = _through_planner(town.network, lane).plan((start, s0), goal)
        return route if lane in route.lane_path else None

    def _setup(self, rng: np.random.Generator) -> bool:
        self.ego_s = 0.0
        model = self.world.model
        mask = (model.geom_user[:, 0] == SemanticClass.STATIC_OBSTACLE) & (model.geom_bodyid == 0)
        xy = model.geom_pos[mask & (model.geom_group == 3), :2]
        keep_xy, keep_s = [], []
        for lane, z0, z1 in self._zones(self.net):
            cl, width = self.net.lanes[lane].centerline, self.net.lanes[lane].width
            for run in (r for r in self.runs if r.lane == lane):
                lo, hi = self.route.s[run.i0] - run.off, self.route.s[run.i1 - 1] - run.off
                for p in xy:
                    pr = cl.project(p)
                    if abs(pr.d) < width and z0 - 2.0 <= pr.s <= z1 + 2.0 and lo - 10.0 <= pr.s <= hi + 2.0:
                        keep_xy.append(p)
                        keep_s.append(pr.s + run.off)
        order = np.argsort(keep_s, kind="stable")
        self.obs_xy = np.asarray(keep_xy, float).reshape(-1, 2)[order]
        self.obs_s = np.asarray(keep_s, float)[order]
        return bool(len(self.obs_s))

    def step(self, ego_s: float, time_s: float) -> None:
        self.ego_s = ego_s

    def critical_objects(self) -> list[CriticalObject]:
        if not self._active:
            return []
        a, b = np.searchsorted(self.obs_s, [self.ego_s - 1.0, self.ego_s + self.horizon_m])
        b = min(b, a + self.max_objects)
        return [CriticalObject("obstacle", "construction", (float(x), float(y))) for x, y in self.obs_xy[a:b]]


@register_scenario("random")
@dataclass(eq=False)
class RandomScenario(Scenario):
    """One of `choices` (names or presets) that is possible in the town, drawn per episode (seeded) with
    probabilities proportional to `weights` (empty: uniform): in plan_route if the env calls it, else in
    reset."""

    choices: tuple[str, ...] = ()  # empty: every registered scenario but this one and those needing lights
    weights: tuple[float, ...] = ()  # one per choice, >= 0; the impossible ones' share goes to the others

    def __post_init__(self) -> None:
        super().__post_init__()
        names = self.choices or [
            n for n, c in SCENARIOS.items() if not issubclass(c, RandomScenario) and not c.needs_lights
        ]
        self.options = [make_scenario(c, route_length_m=self.route_length_m) for c in names]
        weights = tuple(float(w) for w in self.weights)
        finite = all(math.isfinite(w) and w >= 0 for w in weights)
        valid = len(weights) == len(names) and finite and any(weights)
        if weights and not valid:
            raise ValueError(
                f"random scenario: weights {list(self.weights)} must be {len(names)} finite numbers >= 0 "
                f"(one per choice: {', '.join(names)}), not all 0"
            )
        self.option_weights = weights
        self.current: Scenario | None = None
        self._pending: Scenario | None = None

    def _pick(self, town: Town, rng: np.random.Generator) -> Scenario:
        every = range(len(self.options))
        ok = [i for i in every if self.options[i].possible(town)] or list(every)
        w = self.option_weights
        if w:  # a zero weight never draws its choice, even when the others are impossible here
            ok = [i for i in ok if w[i] > 0] or [i for i in every if w[i] > 0]
            p = np.array([w[i] for i in ok])
            return self.options[ok[int(rng.choice(len(ok), p=p / p.sum()))]]
        return self.options[ok[int(rng.integers(len(ok)))]]

    def plan_route(self, town: Town, rng: np.random.Generator) -> Route | None:
        self._pending = self._pick(town, rng)
        return self._pending.plan_route(town, rng)

    def reset(self, rng: np.random.Generator, route: Route, users: RoadUsers, world: World) -> None:
        self.current, self._pending = self._pending or self._pick(world.town, rng), None
        self.current.reset(rng, route, users, world)
        self.route, self._active = route, self.current.active

    def _setup(self, rng: np.random.Generator) -> bool:
        return False  # reset delegates

    def step(self, ego_s: float, time_s: float) -> None:
        if self.current is not None:
            self.current.step(ego_s, time_s)

    def critical_objects(self) -> list[CriticalObject]:
        return self.current.critical_objects() if self.current is not None else []
