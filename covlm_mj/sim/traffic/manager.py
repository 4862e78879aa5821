"""NPC vehicles: a fixed pool of mocap bodies driven along lane paths by the IDM, with a junction rule.

State is kept in arrays over the pool (lane, s, speed, an 8-lane path buffer per vehicle and a dense
vehicle x lane table of path offsets), so one update is one numba kernel call whatever the number of
vehicles. Leaders: the nearest vehicle ahead on the vehicle's own lanes (a car that just turned off into a
sibling connector counts while the two still overlap, a lane-changing car counts on both lanes), a car
about to merge into the same next lane when it is nearer the merge point, the ego and pedestrians off the
sidewalk on every lane that passes close to them, and a stop line (see :mod:`.step`). Junction
rule: before entering a junction lane that crosses or merges with others, a car waits while another car,
the ego or a pedestrian is inside (or a car is committed to) a conflicting lane short of its conflict
point; among waiting cars the first to arrive goes first, so waiting cars cannot deadlock each other.
Roundabout ring lanes have priority: only entering cars wait.

Modules of the package, imported in this order only: :mod:`.state` (the named arrays of
:class:`TrafficState` and the scalar per-vehicle bookkeeping), :mod:`.kernels` and :mod:`.step` (the
update of a state, given the static lane table and parameters) and this one (the manager: spawning,
scenario controls, mocap writes).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from covlm_mj.semantics import SemanticClass
from covlm_mj.sim.traffic.config import DENSITIES, IDMParams, PedestrianParams, TrafficConfig
from covlm_mj.sim.traffic.lanetable import lane_table as build_lane_table
from covlm_mj.sim.traffic.lights import TrafficLights
from covlm_mj.sim.traffic.state import PATH_LEN, LaneLookup, TrafficState, choose_successor, refresh_vehicle
from covlm_mj.sim.traffic.step import step_vehicles, update_poses
from covlm_mj.sim.world import SpecExtension
from covlm_mj.towns.network import RoadNetwork
from covlm_mj.towns.routing import Route
from covlm_mj.towns.signals import signal_plan

__all__ = ["DENSITIES", "IDMParams", "PedestrianParams", "TrafficConfig", "TrafficManager", "VehicleStates"]
__all__ += ["TrafficState", "add_traffic_bodies", "VEHICLE_PREFIX", "PEDESTRIAN_PREFIX", "PARK_Z", "PATH_LEN"]

VEHICLE_PREFIX, PEDESTRIAN_PREFIX = "npc_vehicle_", "npc_pedestrian_"
DEADLOCK_S = 30.0  # s: an NPC that stands still this long (no scenario holds it) counts as deadlocked
PARK_Z = -500.0  # unused pool slots wait far below the ground (beyond every camera's far plane)
TRAFFIC_GROUP = 2  # drawn by default; contype 0 / conaffinity 2: they touch the ego chassis only
_COLORS = [(0.1, 0.2, 0.6), (0.7, 0.7, 0.72), (0.1, 0.1, 0.1), (0.5, 0.1, 0.1), (0.9, 0.9, 0.9)]


def add_traffic_bodies(
    n_vehicles: int,
    n_pedestrians: int,
    vehicle_size: tuple[float, float, float] = (4.5, 1.8, 1.5),
    pedestrian: tuple[float, float] = (0.3, 1.75),
) -> SpecExtension:
    """A World extension adding a pool of parked mocap vehicles (body + cabin box, class VEHICLE) and
    pedestrians (capsule of (radius, height), class PEDESTRIAN), named VEHICLE_PREFIX/PEDESTRIAN_PREFIX+i."""
    box, capsule = mujoco.mjtGeom.mjGEOM_BOX, mujoco.mjtGeom.mjGEOM_CAPSULE
    length, width, height = vehicle_size
    common = dict(contype=0, conaffinity=2, group=TRAFFIC_GROUP)

    def extend(spec: mujoco.MjSpec) -> None:
        spec.nuser_geom = max(spec.nuser_geom, 1)
        base = 0.05  # the body reaches (almost) the ground, as wheels would: cameras see where it stands
        low = 0.55 * height  # lower body from `base` to `base + low`, cabin above
        for i in range(n_vehicles):
            body = spec.worldbody.add_body(name=f"{VEHICLE_PREFIX}{i}", mocap=True, pos=[6.0 * i, 0, PARK_Z])
            rgba = [*_COLORS[i % len(_COLORS)], 1.0]
            ud = [float(SemanticClass.VEHICLE)]
            lower = dict(size=[length / 2, width / 2, low / 2], pos=[0, 0, base + low / 2], rgba=rgba)
            body.add_geom(type=box, userdata=ud, **lower, **common)
            cab = height - base - low
            cabin = dict(
                size=[0.28 * length, width / 2 - 0.1, cab / 2], pos=[-0.08 * length, 0, base + low + cab / 2]
            )
            body.add_geom(type=box, rgba=[0.2, 0.25, 0.3, 1], userdata=ud, **cabin, **common)
        radius, tall = pedestrian
        ud = [float(SemanticClass.PEDESTRIAN)]
        for i in range(n_pedestrians):
            body = spec.worldbody.add_body(
                name=f"{PEDESTRIAN_PREFIX}{i}", mocap=True, pos=[1.0 * i, 8, PARK_Z]
            )
            size = [radius, tall / 2 - radius, 0]
            body.add_geom(type=capsule, size=size, rgba=[0.8, 0.3, 0.2, 1], userdata=ud, **common)

    return extend


def mocap_ids(model: mujoco.MjModel, prefix: str) -> np.ndarray:
    """Mocap indices of the bodies named prefix + 0, 1, ... (in that order)."""
    ids = []
    while (b := mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"{prefix}{len(ids)}")) >= 0:
        ids.append(int(model.body_mocapid[b]))
    return np.asarray(ids, np.intp)


def mocap_index(ids: np.ndarray) -> slice | np.ndarray:
    """A slice when the ids are contiguous (one slice write per step), else the index array."""
    if len(ids) and np.array_equal(ids, np.arange(ids[0], ids[0] + len(ids))):
        return slice(int(ids[0]), int(ids[0]) + len(ids))
    return ids


@dataclass(frozen=True)
class VehicleStates:
    """Active NPC vehicles (copies): pool slot, position, heading, speed, footprint, lane and s."""

    index: np.ndarray
    xy: np.ndarray
    heading: np.ndarray
    speed: np.ndarray
    length: np.ndarray
    width: np.ndarray
    lane: np.ndarray
    s: np.ndarray


class TrafficManager:
    """NPC vehicles of a world: spawns them (seeded), advances them each control step, writes mocap poses.

    The vehicles' arrays live in `state` (a :class:`TrafficState`, replaced at every reset) and cover the
    whole pool; slots from `state.n_used` on are skipped. `lane_table` and `lanes` are static lane data.
    `lane`, `s`, `xy`, `heading`, `active` are the state's arrays (read them, do not rebind them); use
    the methods to change a vehicle."""

    def __init__(self, model: mujoco.MjModel, network: RoadNetwork, cfg: TrafficConfig | None = None):
        cfg = cfg or TrafficConfig()
        self.cfg, self.network, self.idm = cfg, network, cfg.idm
        self.lane_table = t = build_lane_table(network)
        self.lanes = LaneLookup.build(t, self.idm)
        self.lights = TrafficLights(signal_plan(network, cfg.lights), t.n)
        self.mocap_ids = mocap_ids(model, VEHICLE_PREFIX)
        self._mocap = mocap_index(self.mocap_ids)
        self.pool = len(self.mocap_ids)
        length, width, _ = cfg.vehicle_size
        road = np.flatnonzero(t.is_road[:-1] & ~t.avoid[:-1])
        sl = [np.arange(length / 2 + 3, t.length[i] - length / 2 - 3, cfg.spawn_spacing) for i in road]
        self._slot_lane = np.concatenate([np.full(len(a), i) for a, i in zip(sl, road, strict=True)])
        self._slot_s = np.concatenate(sl)
        self._slot_xy = t.locate(self._slot_lane, self._slot_s)[0]
        self.reset(np.random.default_rng(0), n_vehicles=0)

    # --- the state's public arrays ---------------------------------------------------------------
    @property
    def lane(self) -> np.ndarray:
        """(pool,) current lane of each slot (the dummy lane `lane_table.n` for a parked slot)."""
        return self.state.lane

    @property
    def s(self) -> np.ndarray:
        """(pool,) arc length of each vehicle's centre on its lane (m)."""
        return self.state.s_m

    @property
    def xy(self) -> np.ndarray:
        """(pool, 2) world position of each vehicle's centre (m)."""
        return self.state.xy

    @property
    def heading(self) -> np.ndarray:
        """(pool,) world heading of each vehicle (rad)."""
        return self.state.heading_rad

    @property
    def active(self) -> np.ndarray:
        """(pool,) bool: the slot drives in the world (else it is parked below the ground)."""
        return self.state.active

    @property
    def plan_phase(self) -> int:
        """Control steps since the last traffic plan (0: the last `step` planned)."""
        return self.state.plan_phase

    # --- episode ---------------------------------------------------------------------------------
    def reset(self, rng: np.random.Generator, ego_route: Route | None = None, n_vehicles: int | None = None):
        """Clears the pool and spawns `n_vehicles` (default: the config's count) on random road lanes,
        `spawn_spacing` slots apart and `spawn_clearance` from the ego's start."""
        n = self.pool
        want = self.cfg.counts_in(self.network)[0] if n_vehicles is None else n_vehicles
        if want > n:
            raise ValueError(f"{want} vehicles asked for; the model's pool has {n} (see add_traffic_bodies)")
        rng = np.random.default_rng(int(rng.integers(0, 2**63 - 1)))
        length, width, _ = self.cfg.vehicle_size
        self.state = st = TrafficState.allocate(n, self.lane_table.n, length / 2, width / 2, rng)
        self.lights.reset(rng.spawn(1)[0])  # a child stream: the spawn draws stay as without lights
        self._dirty = True
        for i in range(n):
            refresh_vehicle(st, self.lanes, i)
        ok = np.ones(len(self._slot_s), bool)
        if ego_route is not None:
            ok = np.hypot(*(self._slot_xy - ego_route.waypoints[0]).T) > self.cfg.spawn_clearance
        if want > ok.sum():
            warnings.warn(f"only {int(ok.sum())} spawn slots for {want} vehicles", stacklevel=2)
        picks = st.rng.choice(np.flatnonzero(ok), size=min(want, int(ok.sum())), replace=False)
        for k in picks:
            lane = int(self._slot_lane[k])
            speed = 0.5 * self.lane_table.speed_limit[lane] * self.idm.speed_factor[1]
            self.spawn_at(lane, float(self._slot_s[k]), speed)
        update_poses(st, self.lane_table)

    # --- scenario controls -----------------------------------------------------------------------
    def spawn_at(self, lane: int, s: float, speed: float = 0.0, path: Sequence[int] = (), index=None) -> int:
        """Activates a free pool slot (or `index`) at arc length s of `lane`, driving on through `path`
        (lanes after `lane`) then random successors. Returns the slot index."""
        st = self.state
        free = np.flatnonzero(~st.active)
        if index is None and not len(free):
            raise ValueError(f"all {self.pool} vehicle slots are in use")
        i = int(free[0]) if index is None else int(index)
        lo, hi = self.idm.speed_factor
        st.active[i], st.lane[i], st.s_m[i], st.speed_mps[i] = True, lane, s, speed
        st.speed_factor[i] = st.rng.uniform(lo, hi)
        st.n_lane_changes -= int(st.lane_changing[i])
        st.desired_speed_override_mps[i], st.stopped[i], st.committed[i] = np.nan, False, False
        st.lane_changing[i], st.arrival_time_s[i] = False, np.inf
        st.still_since_s[i] = st.time_s
        self.set_path(i, path)
        st.n_used, self._dirty = max(st.n_used, i + 1), True
        self._update_flags()
        update_poses(st, self.lane_table)
        return i

    def remove(self, i: int) -> None:
        """Parks vehicle i (frees its slot)."""
        st = self.state
        st.active[i], st.lane[i], st.speed_mps[i], st.lane_changing[i] = False, self.lane_table.n, 0.0, False
        self._dirty = True
        st.path[i] = self.lane_table.n
        refresh_vehicle(st, self.lanes, i)
        self._update_flags()

    def set_path(self, i: int, lanes: Sequence[int] = ()) -> None:
        """Vehicle i drives on through `lanes` (successors of its lane, in order), then at random."""
        st = self.state
        st.planned_ds_m = None
        path = st.path
        path[i, 0] = st.lane[i]
        for k in range(1, PATH_LEN):
            path[i, k] = (
                lanes[k - 1] if k - 1 < len(lanes) else choose_successor(st, self.lanes, int(path[i, k - 1]))
            )
        refresh_vehicle(st, self.lanes, i)

    def set_stopped(self, i: int, stopped: bool = True) -> None:
        """Freezes vehicle i where it is (speed 0) or releases it."""
        self.state.stopped[i] = stopped
        if stopped:
            self.state.speed_mps[i] = 0.0
        self._update_flags()

    def set_desired_speed(self, i: int, speed: float | None) -> None:
        """Overrides vehicle i's desired speed (m/s); None restores the lane-limit based one."""
        self.state.desired_speed_override_mps[i] = np.nan if speed is None else speed
        self._update_flags()

    def change_lane(self, i: int, target: int | str, distance: float = 20.0) -> None:
        """Moves vehicle i onto the parallel lane `target` ("left", "right" or a lane index) over `distance`
        metres (smooth lateral S-curve); followers on the new lane react at once, on the old one until it
        has mostly left."""
        st = self.state
        a = int(st.lane[i])
        b = self.adjacent_lane(a, target) if isinstance(target, str) else int(target)
        if b < 0:
            raise ValueError(f"lane {self.network.lanes[a].key!r} has no lane to the {target}")
        xy, _ = self.lane_table.locate(np.array([a]), st.s_m[i : i + 1])
        proj = self.network.lanes[b].centerline.project(xy[0])
        st.n_lane_changes += int(not st.lane_changing[i])
        st.lane_changing[i], st.lane_change_from[i], st.lane_change_s_shift_m[i] = True, a, st.s_m[i] - proj.s
        st.lane_change_offset_m[i], st.lane_change_length_m[i] = proj.d, max(distance, 1.0)
        st.lane_change_progress_m[i] = 0.0
        st.lane[i], st.s_m[i], st.committed[i] = b, proj.s, False
        self.set_path(i)
        self._update_flags()
        update_poses(st, self.lane_table)

    def adjacent_lane(self, lane: int, side: str) -> int:
        """The parallel lane to the "left" or "right" of `lane` (same road and direction), or -1."""
        return int(self.lane_table.adjacent[lane, {"left": 0, "right": 1}[side]])

    def vehicle_states(self) -> VehicleStates:
        """Positions, headings, speeds, footprints and lane positions of the active vehicles."""
        st = self.state
        i = np.flatnonzero(st.active)
        xy, h, v, lane, s = st.xy[i], st.heading_rad[i], st.speed_mps[i], st.lane[i], st.s_m[i]
        return VehicleStates(i, xy, h, v, 2 * st.half_length_m[i], 2 * st.half_width_m[i], lane, s)

    @property
    def still_for_s(self) -> np.ndarray:
        """(pool,) seconds each vehicle has stood still (0 while it moves; parked slots count too)."""
        return self.state.time_s - self.state.still_since_s

    def deadlocked(self, min_still_s: float = DEADLOCK_S) -> int:
        """Active vehicles that stood still for `min_still_s` or more without a scenario holding them."""
        st = self.state
        return int(np.count_nonzero(st.active & ~st.stopped & (self.still_for_s >= min_still_s)))

    # --- per step --------------------------------------------------------------------------------
    def step(
        self,
        dt: float,
        ego_xy: np.ndarray | None = None,
        ego_yaw: float = 0.0,
        ego_speed: float = 0.0,
        pedestrian_positions: np.ndarray | None = None,
    ) -> None:
        """Advances every vehicle by dt seconds (IDM, junction rule), given the ego's pose and speed and the
        positions (P, 2) of pedestrians off the sidewalks; call `write` afterwards."""
        self.lights.update(self.state.time_s + dt)
        step_vehicles(
            self.state,
            self.lane_table,
            self.lanes,
            self.cfg,
            dt,
            ego_xy,
            ego_yaw,
            ego_speed,
            pedestrian_positions,
            self.lights.lane_light,
        )

    def write(self, data: mujoco.MjData) -> None:
        """Writes every vehicle's mocap pose (parked slots below the ground)."""
        st, ids = self.state, self.mocap_ids
        m, active = st.n_used, st.active
        if self._dirty:
            park = ids[~active]
            data.mocap_pos[park, 0], data.mocap_pos[park, 1:] = 6.0 * np.arange(len(park)), (0.0, PARK_Z)
            data.mocap_quat[park] = (1.0, 0.0, 0.0, 0.0)
            data.mocap_pos[ids[active], 2] = 0.0
            self._dirty = False
            self._all_active = bool(active[:m].all())
        half = 0.5 * st.heading_rad[:m]
        if self._all_active:
            sl = slice(int(ids[0]), int(ids[0]) + m) if isinstance(self._mocap, slice) else ids[:m]
            data.mocap_pos[sl, :2] = st.xy[:m]
            data.mocap_quat[sl, 0], data.mocap_quat[sl, 3] = np.cos(half), np.sin(half)
        else:
            a = np.flatnonzero(active[:m])
            data.mocap_pos[ids[a], :2] = st.xy[a]
            data.mocap_quat[ids[a], 0], data.mocap_quat[ids[a], 3] = np.cos(half[a]), np.sin(half[a])

    # --- internals -------------------------------------------------------------------------------
    def _update_flags(self) -> None:
        """After a scenario command: plan afresh next step, refresh the frozen mask and the flags that let
        the step skip the frozen / override code."""
        st = self.state
        st.planned_ds_m = None
        st.frozen[:] = st.stopped | ~st.active
        m = st.n_used
        st.any_frozen = bool(st.frozen[:m].any())
        st.any_override = bool((~np.isnan(st.desired_speed_override_mps[:m])).any())
