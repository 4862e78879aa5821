"""The scenario base class, registry and construction: seeded critical-object events (cut-ins,
pedestrians stepping out, stopped cars, oncoming traffic at a left turn, construction zones).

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
from pathlib import Path
from typing import Any, ClassVar

import mujoco
import networkx as nx
import numpy as np
import yaml

from covlm_mj.resources import assets_dir
from covlm_mj.semantics import SemanticClass
from covlm_mj.sim.road_users import RoadUsers
from covlm_mj.sim.traffic.manager import PARK_Z, PATH_LEN, TRAFFIC_GROUP
from covlm_mj.sim.world import SpecExtension, World
from covlm_mj.towns.network import RoadNetwork
from covlm_mj.towns.registry import Town
from covlm_mj.towns.routing import Route

PARKED_PREFIX = "scenario_parked_"
SCENARIOS_DIR = assets_dir("scenarios")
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
class Run:
    """Consecutive route waypoints [i0, i1) on one lane; route s = lane s + off; `k`: index in lane_path."""

    lane: int
    i0: int
    i1: int
    off: float
    k: int


def route_runs(route: Route, network: RoadNetwork) -> list[Run]:
    """The route split into per-lane runs, with the route-s offset of each lane."""
    cut = np.flatnonzero(np.diff(route.lanes)) + 1
    out, k, path = [], 0, route.lane_path
    for a, b in zip(np.r_[0, cut].tolist(), np.r_[cut, len(route.lanes)].tolist(), strict=True):
        lane, m = int(route.lanes[a]), (a + b - 1) // 2
        while k < len(path) - 1 and path[k] != lane:
            k += 1
        off = float(route.s[m] - network.lanes[lane].centerline.project(route.waypoints[m]).s)
        out.append(Run(lane, a, b, off, k))
    return out


def frame_point(network: RoadNetwork, lane: int, s: float, d: float = 0.0) -> tuple[np.ndarray, float]:
    """(xy, heading) at lane position (s, d)."""
    cl = network.lanes[lane].centerline
    h = float(cl.heading_at(s))
    return cl.point_at(s) + d * np.array([-np.sin(h), np.cos(h)]), h


def draw(rng: np.random.Generator, r: tuple[float, float]) -> float:
    return float(rng.uniform(r[0], r[1]))


def goal_after(town: Town, rng: np.random.Generator, lane: int, s0: float, lo: float, hi: float):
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
    needs_lights: ClassVar[bool] = False  # True: only happens with traffic lights on (TrafficConfig.lights)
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
        self.tm, self.peds, self.t = users.vehicles, users.pedestrians, users.vehicles.lane_table
        self.runs = route_runs(route, self.net)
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

    def _path_after(self, run: Run) -> tuple[int, ...]:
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
        xy, _ = frame_point(self.net, lane, s)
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
