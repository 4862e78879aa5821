"""Seeded critical-object events (cut-ins, pedestrians stepping out, stopped cars, oncoming traffic at a
left turn, construction zones) in a small registry of :class:`Scenario` classes users can extend.

What an env calls (the scenario's vehicles and pedestrians use slots of the RoadUsers pools: give the pools
:data:`EXTRA_SLOTS` spare slots, else a scenario takes over the NPC farthest from its event)::

    world = World(town, cfg, extensions=[..., road_users_extension(tcfg, pool), scenario_extension()])
    scenario = make_scenario("cut_in")              # a registered name, a preset name or a YAML path
    route = scenario.plan_route(town, rng) or town.planner.random_route(rng, lo, hi)
    world.reset(...); users.reset(rng, route); scenario.reset(rng, route, users, world)
    scenario.step(tracker.s, data.time); users.step(); world.step(throttle, steer)   # every control step
    info["critical_objects"] = scenario.critical_objects()

Route positions are arc lengths along the route (the tracker's `s`); lane positions are arc lengths along
a lane's centreline (lane frame: d > 0 left of it).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, fields
from functools import lru_cache
from pathlib import Path
from typing import Any, ClassVar

import mujoco
import networkx as nx
import numpy as np
import yaml

from covlm_mj.semantics import SemanticClass
from covlm_mj.sim.lanetable import lane_table
from covlm_mj.sim.pedestrians import WALK
from covlm_mj.sim.road_users import RoadUsers
from covlm_mj.sim.traffic import PARK_Z, PATH_LEN, TRAFFIC_GROUP, mocap_ids
from covlm_mj.sim.world import SpecExtension, World
from covlm_mj.towns.geometry import wrap_angle
from covlm_mj.towns.network import RoadNetwork, RoadOption
from covlm_mj.towns.registry import Town
from covlm_mj.towns.routing import NoRouteError, Route, RoutePlanner

PARKED_PREFIX = "scenario_parked_"
SCENARIOS_DIR = Path(__file__).resolve().parents[2] / "assets" / "scenarios"
DEFAULT_FILE = SCENARIOS_DIR / "default.yaml"
EXTRA_SLOTS = (2, 1)  # (vehicles, pedestrians) a scenario may spawn at once
VEHICLE_SIZE = (4.5, 1.8, 1.5)


@dataclass(frozen=True)
class CriticalObject:
    """An object the event is about (for the oracle and tests; the policy never sees it)."""

    kind: str  # "vehicle" | "pedestrian" | "obstacle"
    role: str  # "cut_in", "stepping_out", "parked", "stopped", "oncoming", "construction"
    xy: tuple[float, float]
    slot: int | None = None  # pool slot in TrafficManager / PedestrianManager, if any


SCENARIOS: dict[str, type[Scenario]] = {}


def register_scenario(name: str):
    """Class decorator: registers a Scenario subclass under `name` (make_scenario finds it)."""

    def deco(cls: type[Scenario]) -> type[Scenario]:
        if name in SCENARIOS:
            raise ValueError(f"scenario {name!r} is already registered ({SCENARIOS[name].__name__})")
        cls.name, SCENARIOS[name] = name, cls
        return cls

    return deco


def scenario_extension(
    n_parked: int = 2, vehicle_size: tuple[float, float, float] = VEHICLE_SIZE
) -> SpecExtension:
    """A World extension adding `n_parked` static mocap cars (class VEHICLE, contype 0, conaffinity 2,
    group 2) named PARKED_PREFIX + i, out of sight (z = PARK_Z) until a scenario parks them."""
    length, width, height = vehicle_size
    box, low = mujoco.mjtGeom.mjGEOM_BOX, 0.55 * height
    common = dict(contype=0, conaffinity=2, group=TRAFFIC_GROUP, userdata=[float(SemanticClass.VEHICLE)])

    def extend(spec: mujoco.MjSpec) -> None:
        spec.nuser_geom = max(spec.nuser_geom, 1)
        for i in range(n_parked):
            body = spec.worldbody.add_body(name=f"{PARKED_PREFIX}{i}", mocap=True, pos=[6.0 * i, -20, PARK_Z])
            lower = dict(size=[length / 2, width / 2, low / 2], pos=[0, 0, 0.25 + low / 2])
            body.add_geom(type=box, rgba=[0.75, 0.7, 0.2, 1], **lower, **common)
            cab = height - 0.25 - low
            cabin = dict(
                size=[0.28 * length, width / 2 - 0.1, cab / 2], pos=[-0.08 * length, 0, 0.25 + low + cab / 2]
            )
            body.add_geom(type=box, rgba=[0.2, 0.25, 0.3, 1], **cabin, **common)

    return extend


@dataclass(frozen=True)
class _Run:
    """Consecutive route waypoints [i0, i1) on one lane; route s = lane s + off; `k`: index in lane_path."""

    lane: int
    i0: int
    i1: int
    off: float
    k: int


def _runs(route: Route, network: RoadNetwork) -> list[_Run]:
    """The route split into per-lane runs, with the route-s offset of each lane."""
    cut = np.flatnonzero(np.diff(route.lanes)) + 1
    out, k, path = [], 0, route.lane_path
    for a, b in zip(np.r_[0, cut].tolist(), np.r_[cut, len(route.lanes)].tolist(), strict=True):
        lane, m = int(route.lanes[a]), (a + b - 1) // 2
        while k < len(path) - 1 and path[k] != lane:
            k += 1
        off = float(route.s[m] - network.lanes[lane].centerline.project(route.waypoints[m]).s)
        out.append(_Run(lane, a, b, off, k))
    return out


def _frame_point(network: RoadNetwork, lane: int, s: float, d: float = 0.0) -> tuple[np.ndarray, float]:
    """(xy, heading) at lane position (s, d)."""
    cl = network.lanes[lane].centerline
    h = float(cl.heading_at(s))
    return cl.point_at(s) + d * np.array([-np.sin(h), np.cos(h)]), h


def _draw(rng: np.random.Generator, r: tuple[float, float]) -> float:
    return float(rng.uniform(r[0], r[1]))


def _goal_after(town: Town, rng: np.random.Generator, lane: int, s0: float, lo: float, hi: float):
    """A random road-lane point (lane, s) between lo and hi metres of driving after (lane, s0), or None."""
    lanes = town.network.lanes
    dist = nx.single_source_dijkstra_path_length(town.planner.graph, lane, cutoff=hi + s0)
    cand = []
    for idx, d in dist.items():  # d: from the start of `lane` to the start of idx
        a, b = max(lo, d - s0 + 1.0), min(hi, d - s0 + lanes[idx].length - 1.0)
        if lanes[idx].kind == "road" and idx != lane and b > a:
            cand.append((idx, d - s0, a, b))
    if not cand:
        return None
    span = np.array([c[3] - c[2] for c in cand])
    idx, begin, a, b = cand[int(rng.choice(len(cand), p=span / span.sum()))]
    return idx, float(rng.uniform(a, b) - begin)


@dataclass(eq=False)
class Scenario(ABC):
    """A seeded event on the ego's route. Subclasses set up the event in `_setup` (True: it is possible
    on this route), advance it in `step` and report it in `critical_objects`."""

    name: ClassVar[str] = ""
    route_length_m: tuple[float, float] = (150.0, 400.0)  # for the routes plan_route draws
    plan_tries: int = 50

    def __post_init__(self) -> None:
        for f in fields(self):
            v, default = getattr(self, f.name), f.default
            if (
                isinstance(default, tuple)
                and len(default) == 2
                and all(isinstance(x, float) for x in default)
            ):
                v = (float(v), float(v)) if isinstance(v, int | float) else tuple(float(x) for x in v)
                if len(v) != 2 or v[0] > v[1]:
                    raise ValueError(f"{self.name}.{f.name} must be a number or [lo, hi] with lo <= hi")
            elif isinstance(v, list):
                v = tuple(v)
            setattr(self, f.name, v)
        self._active, self.route = False, None

    def possible(self, town: Town) -> bool:
        """Whether the event can happen in this town at all."""
        return True

    def plan_route(self, town: Town, rng: np.random.Generator) -> Route | None:
        """A route that contains the event (None: any random route is fine)."""
        return None

    def reset(self, rng: np.random.Generator, route: Route, users: RoadUsers, world: World) -> None:
        """Sets the event up on `route` (after ``users.reset``); writes the poses."""
        self.route, self.users, self.world, self.net = route, users, world, world.town.network
        self.tm, self.peds, self.t = users.vehicles, users.pedestrians, users.vehicles.t
        self.runs = _runs(route, self.net)
        self._reserved: list[int] = []
        self._active = bool(self._setup(rng))
        users.write()
        mujoco.mj_forward(world.model, world.data)

    @abstractmethod
    def _setup(self, rng: np.random.Generator) -> bool: ...

    @abstractmethod
    def step(self, ego_s: float, time_s: float) -> None:
        """Advances the event; call it every control step before ``users.step()``."""

    @abstractmethod
    def critical_objects(self) -> list[CriticalObject]:
        """The event's objects that matter now."""

    @property
    def active(self) -> bool:
        """Whether the event could be set up on this route."""
        return self._active

    # --- helpers for subclasses ------------------------------------------------------------------
    def _ego_speed(self) -> float:
        return self.world.car.speed(self.world.data)

    def _road_spot(self, lo_s: float, margin_lo: float, margin_hi: float, outer: bool = False):
        """The first (run, lane s) at route s >= lo_s on a road lane (not a construction lane; with `outer`
        the outermost of its direction), margin_lo from its start and margin_hi from its end, or None."""
        for run in self.runs:
            lane = self.net.lanes[run.lane]
            if lane.kind != "road" or self.t.avoid[run.lane] or (outer and self.t.adjacent[run.lane, 1] >= 0):
                continue
            a = max(self.route.s[run.i0] - run.off, margin_lo, lo_s - run.off, 0.0)
            b = min(self.route.s[run.i1 - 1] - run.off, lane.length - margin_hi)
            if b >= a:
                return run, float(a)
        return None

    def _path_after(self, run: _Run) -> tuple[int, ...]:
        return self.route.lane_path[run.k + 1 : run.k + PATH_LEN]

    def _clear(self, lanes: dict[int, tuple[float, float]], xy=None, radius: float = 0.0) -> None:
        """Removes NPCs on `lanes` (lane -> s window) or within `radius` of xy (not the scenario's own)."""
        tm = self.tm
        for i in np.flatnonzero(tm.active).tolist():
            w = lanes.get(int(tm.lane[i]))
            near = xy is not None and np.hypot(*(tm.xy[i] - xy)) < radius
            if i not in self._reserved and (near or (w is not None and w[0] <= tm.s[i] <= w[1])):
                tm.remove(i)

    def _vehicle(self, lane: int, s: float, speed: float, path=()) -> int | None:
        """Spawns a scenario vehicle (a free slot, else the NPC farthest from it); None if no pool."""
        tm = self.tm
        if tm.pool == 0:
            return None
        xy, _ = _frame_point(self.net, lane, s)
        self._clear({}, xy, 8.0)
        index = None
        if tm.active.all():
            d = np.hypot(*(tm.xy - xy).T)
            d[self._reserved] = -1.0
            index = int(np.argmax(d))
        i = tm.spawn_at(lane, s, speed, path, index=index)
        self._reserved.append(i)
        return i

    def _pedestrian(self, xy: np.ndarray) -> int | None:
        """A pedestrian slot (free, else the walker farthest from xy) standing at xy; None if no pool."""
        p = self.peds
        if p.pool == 0:
            return None
        free = np.flatnonzero(~p.active)
        i = int(free[0]) if len(free) else int(np.argmax(np.hypot(*(p.xy - xy).T)))
        p.remove(i)
        p.place(i, xy, standing=True)
        return i

    def _vehicle_object(self, role: str, i: int) -> CriticalObject:
        return CriticalObject("vehicle", role, (float(self.tm.xy[i, 0]), float(self.tm.xy[i, 1])), i)


@register_scenario("cut_in")
@dataclass(eq=False)
class CutIn(Scenario):
    """A car in the adjacent same-direction lane, kept (by its desired speed) to reach `lead_m` ahead of the
    ego when the ego's route progress reaches the trigger point, changes into the ego's lane over `change_m`,
    then drives at `cut_speed_factor` x the ego's speed for `release_s` before resuming normal traffic. With
    plan_route the route starts on such a lane and the car is there from the start; on other routes it
    appears `start_gap_m` ahead in the adjacent lane when the ego enters the lane."""

    trigger_m: tuple[float, float] = (10.0, 18.0)  # earliest route progress of the cut-in
    lead_m: tuple[float, float] = (10.0, 14.0)  # centre distance ahead of the ego when it starts changing
    start_gap_m: tuple[float, float] = (0.0, 12.0)  # ahead of the ego when it appears (0: alongside)
    change_m: float = 15.0
    min_gap_m: float = 7.0  # no cut-in closer than this; the event is skipped if it cannot happen
    cut_speed_factor: float = 0.8
    release_s: float = 5.0
    gain: float = 1.0  # 1/s: desired speed = ego speed + gain x (lead - gap) until the cut-in

    def possible(self, town: Town) -> bool:
        return bool((lane_table(town.network).adjacent[:-1] >= 0).any())

    def plan_route(self, town: Town, rng: np.random.Generator) -> Route | None:
        t, lanes = lane_table(town.network), town.network.lanes
        need = self.trigger_m[1] + self.lead_m[1] + self.change_m + 4.0
        ok = [(a >= 0).any() and not t.avoid[a[a >= 0]].all() for a in t.adjacent[:-1]]
        cand = [i for i in range(t.n) if ok[i] and not t.avoid[i] and lanes[i].length > need]
        for _ in range(self.plan_tries if cand else 0):
            lane, s0 = int(rng.choice(cand)), float(rng.uniform(1.0, 4.0))
            goal = _goal_after(town, rng, lane, s0, *self.route_length_m)
            if goal is not None:
                return town.planner.plan((lane, s0), goal)
        return None

    def _setup(self, rng: np.random.Generator) -> bool:
        trig, self.lead, self.gap0 = (_draw(rng, r) for r in (self.trigger_m, self.lead_m, self.start_gap_m))
        self.slot, self.phase, self.v_set = None, 0, -1.0
        if self.tm.pool == 0:
            return False
        for run in self.runs:
            adj = [int(a) for a in self.t.adjacent[run.lane] if a >= 0 and not self.t.avoid[a]]
            if not adj or self.net.lanes[run.lane].kind != "road" or self.t.avoid[run.lane]:
                continue
            lane = self.net.lanes[run.lane]
            late = run.i0 > 0  # the car appears when the ego enters the lane: give it 5-15 m to move
            a = max(trig - run.off, self.route.s[run.i0] - run.off + 5.0 * late)
            b = min(self.route.s[run.i1 - 1] - run.off, lane.length) - self.lead - self.change_m - 2.0
            if b - a < 10.0 * late:
                continue
            pick = adj[int(rng.integers(len(adj)))]
            self.run, self.adj, self.trig_s, self.last_s = run, pick, float(a), float(b)
            if not late:  # the route starts on this lane: the car is there from the start
                self._spawn(float(self.route.s[0]), self._ego_speed())
            return True
        return False

    def _spawn(self, ego_s: float, v_ego: float) -> None:
        e = ego_s - self.run.off
        xy, _ = _frame_point(self.net, self.run.lane, min(e + self.gap0, self.trig_s + self.lead))
        adj_line = self.net.lanes[self.adj].centerline
        s_adj = min(max(adj_line.project(xy).s, 3.0), adj_line.length - 3.0)
        self.a2l = self.net.lanes[self.run.lane].centerline.project(adj_line.point_at(s_adj)).s - s_adj
        self._clear({self.adj: (s_adj - 12.0, np.inf), self.run.lane: (e + 4.0, np.inf)})
        self.slot = self._vehicle(self.adj, s_adj, v_ego)
        self.phase = 1 if self.slot is not None else 3

    def step(self, ego_s: float, time_s: float) -> None:
        if not self._active or self.phase == 3:
            return
        e = ego_s - self.run.off  # the ego on its lane
        if self.phase == 0:
            if ego_s >= self.route.s[self.run.i0]:
                self._spawn(ego_s, self._ego_speed())
            return
        tm, i = self.tm, self.slot
        if self.phase == 1:
            if int(tm.lane[i]) != self.adj or e > self.last_s:  # it drove off, or the ego passed the point
                tm.set_desired_speed(i, None)
                self.phase = 3
                return
            n = float(tm.s[i]) + self.a2l  # the car's position on the ego's lane
            if e >= self.trig_s and n - e >= self.min_gap_m:
                tm.change_lane(i, self.run.lane, self.change_m)
                tm.set_path(i, self._path_after(self.run))
                tm.set_desired_speed(i, self.cut_speed_factor * max(self._ego_speed(), 2.0))
                self.phase, self.t_release = 2, time_s + self.release_s
                return
            v = self._ego_speed() + self.gain * (self.lead - (n - e))  # keep `lead` ahead of the ego
            v = min(max(v, 0.5), 1.3 * float(self.t.speed_limit[self.adj]))
            if abs(v - self.v_set) > 0.25:
                tm.set_desired_speed(i, v)
                self.v_set = v
        elif time_s >= self.t_release:
            tm.set_desired_speed(i, None)
            self.phase = 3

    def critical_objects(self) -> list[CriticalObject]:
        if not self._active or self.phase not in (1, 2):
            return []
        return [self._vehicle_object("cut_in", self.slot)]


@register_scenario("pedestrian_stepping_out")
@dataclass(eq=False)
class PedestrianSteppingOut(Scenario):
    """A car parked just outside the carriageway on the ego's right (on the kerb, `curb_gap_m` from the
    road edge) `distance_m` along the route, and a pedestrian standing hidden in front of it (seen from the
    ego) who walks straight across the road to the far sidewalk when the ego is `trigger_m` away."""

    distance_m: tuple[float, float] = (40.0, 150.0)  # route distance from the ego's start to the car
    trigger_m: tuple[float, float] = (15.0, 25.0)
    walk_speed_mps: tuple[float, float] = (1.4, 2.0)
    curb_gap_m: float = 0.3
    ahead_of_car_m: float = 0.6  # gap between the car's front and the pedestrian

    def _setup(self, rng: np.random.Generator) -> bool:
        dist, self.trig, self.speed = (
            _draw(rng, r) for r in (self.distance_m, self.trigger_m, self.walk_speed_mps)
        )
        self.state, self.ped, self.ego_s = 0, None, float(self.route.s[0])
        parked = mocap_ids(self.world.model, PARKED_PREFIX)
        length, width, _ = VEHICLE_SIZE
        margins = (max(length / 2 + 2.0, self.trig + 3.0), length / 2 + self.ahead_of_car_m + 3.0)  # the ego
        # is on the same lane, behind the car, when the pedestrian steps out
        spot = self._road_spot(dist, *margins, outer=True) or self._road_spot(dist, *margins)
        if spot is None or not len(parked) or self.peds.pool == 0:
            return False
        run, s_car = spot
        lane = self.net.lanes[run.lane]
        road = self.net.roads[lane.road]
        forward = run.lane in road.forward
        group = road.forward if forward else road.backward
        outer = (len(group) - lane.lane_number - 0.5) * lane.width
        d_car = -(outer + self.curb_gap_m + width / 2)
        inner = (lane.lane_number + 0.5) * lane.width + (road.left_width if forward else road.right_width)
        d_end = inner + (road.sidewalk / 2 if road.sidewalk > 0 else 1.0)
        xy, h = _frame_point(self.net, run.lane, s_car, d_car)
        z = self.world.cfg.scene.sidewalk_z if road.sidewalk > 0 else 0.0
        self.car_xy, self.car_s = xy, s_car + run.off
        data = self.world.data
        data.mocap_pos[parked[0]] = (*xy, z)
        data.mocap_quat[parked[0]] = (np.cos(h / 2), 0.0, 0.0, np.sin(h / 2))
        s_ped = s_car + length / 2 + self.ahead_of_car_m
        self.start, _ = _frame_point(self.net, run.lane, s_ped, d_car)
        self.end, _ = _frame_point(self.net, run.lane, s_ped, d_end)
        self.ped_s, self.lane, self.lane_s = s_ped + run.off, run.lane, s_ped
        self.ped = self._pedestrian(self.start)
        return True

    def step(self, ego_s: float, time_s: float) -> None:
        self.ego_s = ego_s
        if not self._active or self.state == 2:
            return
        if self.state == 0:
            if self.ped_s - ego_s <= self.trig:
                self.peds.cross_at(self.ped, self.start, self.end, 0.0, self.speed)
                self.state, self.trigger_ego_s = 1, ego_s
        elif self.peds.mode[self.ped] == WALK or ego_s > self.ped_s + 3.0:  # across, or passed
            self.state = 2

    def critical_objects(self) -> list[CriticalObject]:
        if not self._active:
            return []
        out = []
        if self.state == 1:
            xy = self.peds.xy[self.ped]
            out.append(CriticalObject("pedestrian", "stepping_out", (float(xy[0]), float(xy[1])), self.ped))
        if self.ego_s < self.car_s + VEHICLE_SIZE[0] / 2:
            out.append(CriticalObject("vehicle", "parked", (float(self.car_xy[0]), float(self.car_xy[1]))))
        return out


@register_scenario("stopped_vehicle")
@dataclass(eq=False)
class StoppedVehicle(Scenario):
    """A broken-down car stopped in the ego's lane `distance_m` along the route. So that one-lane towns
    stay passable it drives off (along the route) once the ego, within `near_m` behind it, has stood still
    for `wait_s`, or `max_wait_s` after the ego came within `near_m`, or when the ego has passed it."""

    distance_m: tuple[float, float] = (60.0, 120.0)
    near_m: float = 25.0  # centre-to-centre route distance that counts as "behind it"
    wait_s: float = 3.0
    max_wait_s: float = 30.0
    stop_speed_mps: float = 0.3

    def _setup(self, rng: np.random.Generator) -> bool:
        dist = _draw(rng, self.distance_m)
        self.slot, self.released, self.t_near, self.t_stop = None, False, None, None
        spot = self._road_spot(dist, VEHICLE_SIZE[0] / 2 + 1.0, VEHICLE_SIZE[0] / 2 + 1.0)
        if spot is None or self.tm.pool == 0:
            return False
        run, s = spot
        self._clear({run.lane: (s - 40.0, s + 10.0)})
        self.slot = self._vehicle(run.lane, s, 0.0, self._path_after(run))
        self.tm.set_stopped(self.slot, True)
        self.stop_s = s + run.off
        return True

    def step(self, ego_s: float, time_s: float) -> None:
        if not self._active or self.released:
            return
        gap = self.stop_s - ego_s
        if gap > self.near_m:
            return
        if self.t_near is None:
            self.t_near = time_s
        if self._ego_speed() < self.stop_speed_mps:
            self.t_stop = time_s if self.t_stop is None else self.t_stop
        else:
            self.t_stop = None
        waited = self.t_stop is not None and time_s - self.t_stop >= self.wait_s
        if waited or time_s - self.t_near >= self.max_wait_s or gap < -5.0:
            self.tm.set_stopped(self.slot, False)
            self.released, self.release_time = True, time_s

    def critical_objects(self) -> list[CriticalObject]:
        if not self._active or self.released:
            return []
        return [self._vehicle_object("stopped", self.slot)]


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
class OncomingTurn(Scenario):
    """Where the route turns LEFT at a junction with an opposite approach, a car is spawned on that approach
    (innermost lane) when the ego is `arm_m` from the junction, going straight, its desired speed set every
    step so that it reaches the junction when the ego's current speed would bring the ego there."""

    min_distance_m: float = 30.0  # the turn must start at least this far along the route
    arm_m: float = 60.0
    npc_speed_mps: tuple[float, float] = (6.0, 9.0)
    expected_speed_mps: float = 6.0  # assumed ego speed while it is slower

    def possible(self, town: Town) -> bool:
        net = town.network
        return any(
            ln.option == RoadOption.LEFT and _oncoming(net, ln.index)
            for ln in net.lanes
            if ln.kind == "connector"
        )

    def _turn(self, network: RoadNetwork, runs: list[_Run]) -> tuple[int, tuple[int, int]] | None:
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
            if self._turn(town.network, _runs(route, town.network)) is not None:
                return route
        return None

    def _setup(self, rng: np.random.Generator) -> bool:
        self.v_npc, self.slot, self.phase, self.v_set = _draw(rng, self.npc_speed_mps), None, 0, -1.0
        found = self._turn(self.net, self.runs)
        if found is None or self.tm.pool == 0:
            return False
        k, (self.approach, self.straight) = found
        self.entry_s, self.exit_s = self.runs[k].off, self.runs[k + 1].off
        self.app_len = self.net.lanes[self.approach].length
        if self.entry_s - float(self.route.s[0]) <= self.arm_m:
            self._spawn(float(self.route.s[0]), self._ego_speed())
        return True

    def _spawn(self, ego_s: float, v_ego: float) -> None:
        eta = (self.entry_s - ego_s) / max(v_ego, self.expected_speed_mps)
        s = max(self.app_len - self.v_npc * eta, 3.0)
        v = min(self.v_npc, (self.app_len - s) / max(eta, 0.1))
        self._clear({self.approach: (s - 10.0, np.inf), self.straight: (-np.inf, np.inf)})
        path = (self.straight, *self.net.lanes[self.straight].successors[:1])
        self.slot = self._vehicle(self.approach, s, v, path)
        self.phase = 1 if self.slot is not None else 3
        if self.slot is not None:
            self.tm.set_desired_speed(self.slot, v)
            self.v_set = v

    def step(self, ego_s: float, time_s: float) -> None:
        if not self._active or self.phase == 3:
            return
        if self.phase == 0:
            if ego_s > self.entry_s - 5.0:  # too late to set it up
                self.phase = 3
            elif self.entry_s - ego_s <= self.arm_m:
                self._spawn(ego_s, self._ego_speed())
            return
        tm, i = self.tm, self.slot
        if self.phase == 1:
            rem_e = self.entry_s - ego_s
            if int(tm.lane[i]) != self.approach or rem_e <= 0.0:  # in the junction, or the ego is
                tm.set_desired_speed(i, None)
                self.phase = 2
            else:
                eta = max(rem_e / max(self._ego_speed(), 2.0), 0.1)
                v_max = 1.3 * float(self.t.speed_limit[self.approach])
                v = min(max((self.app_len - float(tm.s[i])) / eta, 1.0), v_max)
                if abs(v - self.v_set) > 0.25:
                    tm.set_desired_speed(i, v)
                    self.v_set = v
        if self.phase == 2 and ego_s > self.exit_s:
            self.phase = 3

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
        goal = _goal_after(town, rng, lane, z1, *self.exit_m) or (lane, lanes[lane].length - 1.0)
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
    """One of `choices` (names or presets) that is possible in the town, drawn per episode (seeded): in
    plan_route if the env calls it, else in reset."""

    choices: tuple[str, ...] = ()  # empty: every registered scenario but this one

    def __post_init__(self) -> None:
        super().__post_init__()
        names = self.choices or [n for n, c in SCENARIOS.items() if not issubclass(c, RandomScenario)]
        self.options = [make_scenario(c, route_length_m=self.route_length_m) for c in names]
        self.current: Scenario | None = None
        self._pending: Scenario | None = None

    def _pick(self, town: Town, rng: np.random.Generator) -> Scenario:
        ok = [s for s in self.options if s.possible(town)] or self.options
        return ok[int(rng.integers(len(ok)))]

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


# --- construction from names, presets and files --------------------------------------------------------
def load_presets(path: str | Path = DEFAULT_FILE) -> dict[str, dict[str, Any]]:
    """Scenario presets of a YAML file: name -> {type: <registered scenario>, <field>: value, ...}."""
    with open(path) as f:
        data = yaml.safe_load(f) or {}
    if not isinstance(data, dict) or not all(isinstance(v, dict) for v in data.values()):
        raise ValueError(f"{path}: a scenario file maps preset names to {{type: ..., <field>: ...}} mappings")
    return data


def available_scenarios() -> list[str]:
    """Registered scenario names, then the presets of the default file."""
    return [*SCENARIOS, *(n for n in load_presets() if n not in SCENARIOS)]


def _build(entry: dict[str, Any], overrides: dict[str, Any], where: str) -> Scenario:
    params = {**entry, **overrides}
    kind = params.pop("type", None)
    if kind not in SCENARIOS:
        raise ValueError(
            f"{where}: scenario type {kind!r} is not registered; valid types: {', '.join(SCENARIOS)}"
        )
    cls = SCENARIOS[kind]
    valid = [f.name for f in fields(cls)]
    unknown = sorted(set(params) - set(valid))
    if unknown:
        raise ValueError(f"{where}: unknown parameter(s) {unknown} for {kind!r}; valid: {', '.join(valid)}")
    return cls(**params)


def make_scenario(spec: str | Path | dict[str, Any], **overrides: Any) -> Scenario:
    """A scenario from a registered name, a preset of assets/scenarios/default.yaml, a dict {type: ...,
    <field>: ...} or a YAML file path (one preset, or `file.yaml:preset`); `overrides` set fields."""
    if isinstance(spec, dict):
        return _build(spec, overrides, "scenario dict")
    text = str(spec)
    if text in SCENARIOS:
        return _build({"type": text}, overrides, text)
    presets = load_presets()
    if text in presets:
        return _build(presets[text], overrides, f"preset {text!r}")
    path, key = Path(text), None
    if not path.is_file() and ":" in text:
        head, _, key = text.rpartition(":")
        path = Path(head)
    if path.suffix in (".yaml", ".yml") and path.is_file():
        found = load_presets(path)
        if key is None and len(found) == 1:
            key = next(iter(found))
        if key not in found:
            raise ValueError(f"{path}: pick a preset with '{path}:<name>'; presets: {', '.join(found)}")
        return _build(found[key], overrides, f"{path}:{key}")
    raise ValueError(
        f"unknown scenario {text!r}; valid names: {', '.join(available_scenarios())}; "
        "or pass a path to a scenario YAML file"
    )
