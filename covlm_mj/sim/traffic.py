"""NPC vehicles: a fixed pool of mocap bodies driven along lane paths by the IDM, with a junction rule.

State is kept in arrays over the pool (lane, s, speed, an 8-lane path buffer per vehicle and a dense
vehicle x lane table of path offsets), so one update is a few dozen numpy operations whatever the number of
vehicles. Leaders: the nearest vehicle ahead on the vehicle's own lanes (a car that just turned off into a
sibling connector counts while the two still overlap, a lane-changing car counts on both lanes), a car
about to merge into the same next lane when it is nearer the merge point, the ego and pedestrians off the
sidewalk on every lane that passes close to them, and a stop line (see :mod:`traffic_step`). Junction
rule: before entering a junction lane that crosses or merges with others, a car waits while another car,
the ego or a pedestrian is inside (or a car is committed to) a conflicting lane short of its conflict
point; among waiting cars the first to arrive goes first, so waiting cars cannot deadlock each other.
Roundabout ring lanes have priority: only entering cars wait.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from covlm_mj.semantics import SemanticClass
from covlm_mj.sim.lanetable import MAX_SIBLINGS, lane_table
from covlm_mj.sim.traffic_config import DENSITIES, IDMParams, PedestrianParams, TrafficConfig
from covlm_mj.sim.traffic_step import INVALID, MAX_OBSTACLE_ENTRIES, step_vehicles
from covlm_mj.sim.world import SpecExtension
from covlm_mj.towns.network import RoadNetwork
from covlm_mj.towns.routing import Route

__all__ = ["DENSITIES", "IDMParams", "PedestrianParams", "TrafficConfig", "TrafficManager", "VehicleStates"]
__all__ += ["add_traffic_bodies", "VEHICLE_PREFIX", "PEDESTRIAN_PREFIX", "PARK_Z"]

VEHICLE_PREFIX, PEDESTRIAN_PREFIX = "npc_vehicle_", "npc_pedestrian_"
PARK_Z = -500.0  # unused pool slots wait far below the ground (beyond every camera's far plane)
TRAFFIC_GROUP = 2  # drawn by default; contype 0 / conaffinity 2: they touch the ego chassis only
PATH_LEN = 8  # lanes per vehicle path buffer (>= 64 m: lanes are >= 8 m long)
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

    Per-vehicle arrays cover the whole pool; slots past the highest active one are skipped. `lane`, `s`,
    `hl`, `v` are the first `pool` entries of the leader-entry buffers (see :mod:`traffic_step`)."""

    def __init__(self, model: mujoco.MjModel, network: RoadNetwork, cfg: TrafficConfig | None = None):
        cfg = cfg or TrafficConfig()
        self.cfg, self.network, self.p = cfg, network, cfg.idm
        self.t = t = lane_table(network)
        self._ids = mocap_ids(model, VEHICLE_PREFIX)
        self._mocap = mocap_index(self._ids)
        self.pool = n = len(self._ids)
        L = t.n
        self.v_curve = np.sqrt(self.p.lateral_accel * t.min_radius)
        names = ("length", "inv_ds", "off", "nseg", "is_road", "has_conflict", "merge_target", "in_junction")
        self._lists = {k: getattr(t, k).tolist() for k in (*names, "speed_limit")}
        self._lists["v_curve"] = self.v_curve.tolist()
        good = [[int(x) for x in succ if not t.avoid[x]] for succ in t.successors]
        self._succ = [g or succ.tolist() for g, succ in zip(good, t.successors, strict=True)]
        size = n + n * (MAX_SIBLINGS + 1) + MAX_OBSTACLE_ENTRIES  # vehicles, then pseudo-entries
        self.e_lane, self.e_s, self.e_hl, self.e_v = np.full(size, L, np.intp), *np.zeros((3, size))
        self.lane, self.s, self.hl, self.v = self.e_lane[:n], self.e_s[:n], self.e_hl[:n], self.e_v[:n]
        self.hw = np.zeros(n)
        self.path, self.cum = np.zeros((n, PATH_LEN), np.intp), np.zeros((n, PATH_LEN + 1))
        self.D = np.full((n, L + 1), INVALID)
        # per-vehicle copies of lane attributes, refreshed when a vehicle changes lane (see _row)
        self.cur_len, self.cur_inv = np.zeros(n), np.ones(n)
        self.cur_off, self.cur_kmax = np.zeros(n, np.intp), np.zeros(n, np.intp)
        self.approach_ok, self.merge_ok = np.zeros(n, bool), np.zeros(n, bool)
        self.occ_lane, self.occ_sub = np.full(size, L, np.intp), np.zeros(size)  # junction occupancy
        self.sib_lane, self.sib_ov = np.full((n, MAX_SIBLINGS), L, np.intp), np.zeros((n, MAX_SIBLINGS))
        self.vk2, self.end_s = np.zeros((n, 3)), np.full(n, np.inf)
        self.gapbuf, self.vbuf, self.ar = np.zeros((n, 3)), np.zeros((n, 3)), np.arange(n)
        length, width, _ = cfg.vehicle_size
        road = np.flatnonzero(t.is_road[:-1] & ~t.avoid[:-1])
        sl = [np.arange(length / 2 + 3, t.length[i] - length / 2 - 3, cfg.spawn_spacing) for i in road]
        self._slot_lane = np.concatenate([np.full(len(a), i) for a, i in zip(sl, road, strict=True)])
        self._slot_s = np.concatenate(sl)
        self._slot_xy = t.locate(self._slot_lane, self._slot_s)[0]
        self.reset(np.random.default_rng(0), n_vehicles=0)

    # --- episode ---------------------------------------------------------------------------------
    def reset(self, rng: np.random.Generator, ego_route: Route | None = None, n_vehicles: int | None = None):
        """Clears the pool and spawns `n_vehicles` (default: the config's count) on random road lanes,
        `spawn_spacing` slots apart and `spawn_clearance` from the ego's start."""
        n, L = self.pool, self.t.n
        want = self.cfg.counts[0] if n_vehicles is None else n_vehicles
        if want > n:
            raise ValueError(f"{want} vehicles asked for; the model's pool has {n} (see add_traffic_bodies)")
        self.rng = np.random.default_rng(int(rng.integers(0, 2**63 - 1)))
        length, width, _ = self.cfg.vehicle_size
        self.e_lane[:], self.e_s[:], self.e_v[:], self.hl[:], self.hw[:] = L, 0.0, 0.0, length / 2, width / 2
        self.path[:], self.cum[:], self.D[:], self.end_s[:] = L, 0.0, INVALID, np.inf
        self.active, self.frozen = np.zeros(n, bool), np.ones(n, bool)
        self.vfac, self.v_override = np.ones(n), np.full(n, np.nan)
        self.stopped, self.committed = np.zeros(n, bool), np.zeros(n, bool)
        self.t_arrive, self.time = np.full(n, np.inf), 0.0
        self.lc_on, self.lc_old = np.zeros(n, bool), np.full(n, L, np.intp)
        self.lc_d0, self.lc_ds, self.lc_prog, self.lc_total = (
            np.zeros(n),
            np.zeros(n),
            np.zeros(n),
            np.ones(n),
        )
        self.xy, self.heading = np.zeros((n, 2)), np.zeros(n)
        self._m, self._dirty, self._flags, self.n_lane_changes, self.n_dead = 0, True, (False, False), 0, 0
        self._phase, self._ds = 0, None  # plan phase and the planned displacement per step
        for i in range(n):
            self._row(i)
        ok = np.ones(len(self._slot_s), bool)
        if ego_route is not None:
            ok = np.hypot(*(self._slot_xy - ego_route.waypoints[0]).T) > self.cfg.spawn_clearance
        if want > ok.sum():
            warnings.warn(f"only {int(ok.sum())} spawn slots for {want} vehicles", stacklevel=2)
        picks = self.rng.choice(np.flatnonzero(ok), size=min(want, int(ok.sum())), replace=False)
        for k in picks:
            lane = int(self._slot_lane[k])
            speed = 0.5 * self.t.speed_limit[lane] * self.p.speed_factor[1]
            self.spawn_at(lane, float(self._slot_s[k]), speed)
        self._poses()

    # --- scenario controls -----------------------------------------------------------------------
    def spawn_at(self, lane: int, s: float, speed: float = 0.0, path: Sequence[int] = (), index=None) -> int:
        """Activates a free pool slot (or `index`) at arc length s of `lane`, driving on through `path`
        (lanes after `lane`) then random successors. Returns the slot index."""
        free = np.flatnonzero(~self.active)
        if index is None and not len(free):
            raise ValueError(f"all {self.pool} vehicle slots are in use")
        i = int(free[0]) if index is None else int(index)
        lo, hi = self.p.speed_factor
        self.active[i], self.lane[i], self.s[i], self.v[i] = True, lane, s, speed
        self.vfac[i] = self.rng.uniform(lo, hi)
        self.n_lane_changes -= int(self.lc_on[i])
        self.v_override[i], self.stopped[i], self.committed[i], self.lc_on[i] = np.nan, False, False, False
        self.t_arrive[i] = np.inf
        self.set_path(i, path)
        self._m, self._dirty = max(self._m, i + 1), True
        self._update_flags()
        self._poses()
        return i

    def remove(self, i: int) -> None:
        """Parks vehicle i (frees its slot)."""
        self.active[i], self.lane[i], self.v[i], self.lc_on[i], self._dirty = (
            False,
            self.t.n,
            0.0,
            False,
            True,
        )
        self.path[i] = self.t.n
        self._row(i)
        self._update_flags()

    def set_path(self, i: int, lanes: Sequence[int] = ()) -> None:
        """Vehicle i drives on through `lanes` (successors of its lane, in order), then at random."""
        self._ds = None
        self.path[i, 0] = self.lane[i]
        for k in range(1, PATH_LEN):
            self.path[i, k] = lanes[k - 1] if k - 1 < len(lanes) else self._choose(int(self.path[i, k - 1]))
        self._row(i)

    def set_stopped(self, i: int, stopped: bool = True) -> None:
        """Freezes vehicle i where it is (speed 0) or releases it."""
        self.stopped[i] = stopped
        if stopped:
            self.v[i] = 0.0
        self._update_flags()

    def set_desired_speed(self, i: int, speed: float | None) -> None:
        """Overrides vehicle i's desired speed (m/s); None restores the lane-limit based one."""
        self.v_override[i] = np.nan if speed is None else speed
        self._update_flags()

    def change_lane(self, i: int, target: int | str, distance: float = 20.0) -> None:
        """Moves vehicle i onto the parallel lane `target` ("left", "right" or a lane index) over `distance`
        metres (smooth lateral S-curve); followers on the new lane react at once, on the old one until it
        has mostly left."""
        a = int(self.lane[i])
        b = self.adjacent_lane(a, target) if isinstance(target, str) else int(target)
        if b < 0:
            raise ValueError(f"lane {self.network.lanes[a].key!r} has no lane to the {target}")
        xy, _ = self.t.locate(np.array([a]), self.s[i : i + 1])
        proj = self.network.lanes[b].centerline.project(xy[0])
        self.n_lane_changes += int(not self.lc_on[i])
        self.lc_on[i], self.lc_old[i], self.lc_ds[i] = True, a, self.s[i] - proj.s
        self.lc_d0[i], self.lc_total[i], self.lc_prog[i] = proj.d, max(distance, 1.0), 0.0
        self.lane[i], self.s[i], self.committed[i] = b, proj.s, False
        self.set_path(i)
        self._update_flags()
        self._poses()

    def adjacent_lane(self, lane: int, side: str) -> int:
        """The parallel lane to the "left" or "right" of `lane` (same road and direction), or -1."""
        return int(self.t.adjacent[lane, {"left": 0, "right": 1}[side]])

    def vehicle_states(self) -> VehicleStates:
        """Positions, headings, speeds, footprints and lane positions of the active vehicles."""
        i = np.flatnonzero(self.active)
        xy, h, v, lane, s = self.xy[i], self.heading[i], self.v[i], self.lane[i], self.s[i]
        return VehicleStates(i, xy, h, v, 2 * self.hl[i], 2 * self.hw[i], lane, s)

    # --- internals -------------------------------------------------------------------------------
    def _update_flags(self) -> None:
        self._ds = None  # a scenario command: plan afresh next step
        self.frozen[:] = self.stopped | ~self.active
        m = self._m
        self._flags = (bool(self.frozen[:m].any()), bool((~np.isnan(self.v_override[:m])).any()))

    def _choose(self, lane: int) -> int:
        """A random successor of `lane` (avoiding construction zones if it can); the dummy at a dead end."""
        pool = self._succ[lane]
        if len(pool) < 2:
            return pool[0] if pool else self.t.n
        return pool[int(self.rng.random() * len(pool))]

    def _row(self, i: int) -> None:
        """Refreshes vehicle i's path offsets (cum, D) and its copies of lane attributes (scalar code:
        this runs only when a vehicle enters a new lane)."""
        t, row, lists = self.t, self.D[i], self._lists
        lens = lists["length"]
        path = self.path[i].tolist()
        lane, nxt, L = path[0], path[1], t.n
        cum, c = [0.0], 0.0
        for ln in path:
            c += lens[ln]
            cum.append(c)
        self.cum[i] = cum
        row[:] = INVALID
        for k in range(PATH_LEN - 1, -1, -1):
            row[path[k]] = cum[k]
        if self.lc_on[i] and self.lc_old[i] != L:
            row[self.lc_old[i]] = -self.lc_ds[i]
        row[L] = INVALID
        self.cur_len[i], self.cur_inv[i] = lens[lane], lists["inv_ds"][lane]
        self.cur_off[i], self.cur_kmax[i] = lists["off"][lane], lists["nseg"][lane] - 1
        active, committed, hl = bool(self.active[i]), bool(self.committed[i]), float(self.hl[i])
        self.approach_ok[i] = (
            active and lists["is_road"][lane] and lists["has_conflict"][nxt] and not committed
        )
        self.merge_ok[i] = active and lists["merge_target"][nxt]
        if lists["in_junction"][lane]:
            self.occ_lane[i], self.occ_sub[i] = lane, hl
        elif committed:
            self.occ_lane[i], self.occ_sub[i] = nxt, lens[lane] + hl
        else:
            self.occ_lane[i], self.occ_sub[i] = L, 0.0
        self.sib_lane[i], self.sib_ov[i] = t.siblings[lane], t.sibling_overlap[lane]
        f, limit, curve = float(self.vfac[i]), lists["speed_limit"], lists["v_curve"]
        self.vk2[i] = [min(f * limit[x], curve[x]) ** 2 for x in path[:3]]
        was_dead = self.end_s[i] < np.inf
        end = next((cum[k] for k in (1, 2) if path[k] == L), np.inf) if active else np.inf
        self.end_s[i] = end
        self.n_dead += int(end < np.inf) - int(was_dead)

    def _advance_lane(self, i: int) -> None:
        while self.s[i] >= self.cur_len[i]:
            if self.path[i, 1] == self.t.n:  # dead end
                self.s[i], self.v[i] = self.cur_len[i] - 1e-3, 0.0
                break
            self.s[i] -= self.cur_len[i]
            self.path[i, :-1] = self.path[i, 1:]
            self.path[i, -1] = self._choose(int(self.path[i, -2]))
            self.lane[i], self.committed[i], self.t_arrive[i] = self.path[i, 0], False, np.inf
            self.lc_old[i] = self.t.n
            self._row(i)

    def _poses(self) -> None:
        m, t = self._m, self.t
        u = self.s[:m] * self.cur_inv[:m]
        k = u.astype(np.intp)
        np.minimum(k, self.cur_kmax[:m], out=k)
        idx = self.cur_off[:m] + k
        p = t.xyh[idx]
        p += t.dxyh[idx] * (u - k)[:, None]
        xy, h = p[:, :2], p[:, 2]
        if self.n_lane_changes:
            q = np.clip(self.lc_prog[:m] / self.lc_total[:m], 0.0, 1.0)
            d = self.lc_d0[:m] * (1.0 - q * q * (3.0 - 2.0 * q)) * self.lc_on[:m]
            dd = -self.lc_d0[:m] * 6.0 * q * (1.0 - q) / self.lc_total[:m]
            xy = xy + d[:, None] * np.stack([-np.sin(h), np.cos(h)], axis=1)
            h = h + np.arctan(dd) * self.lc_on[:m]
        self.xy[:m], self.heading[:m] = xy, h

    def write(self, data: mujoco.MjData) -> None:
        """Writes every vehicle's mocap pose (parked slots below the ground)."""
        m, ids = self._m, self._ids
        if self._dirty:
            park = ids[~self.active]
            data.mocap_pos[park, 0], data.mocap_pos[park, 1:] = 6.0 * np.arange(len(park)), (0.0, PARK_Z)
            data.mocap_quat[park] = (1.0, 0.0, 0.0, 0.0)
            data.mocap_pos[ids[self.active], 2] = 0.0
            self._dirty = False
            self._all_active = bool(self.active[:m].all())
        half = 0.5 * self.heading[:m]
        if self._all_active:
            sl = slice(int(ids[0]), int(ids[0]) + m) if isinstance(self._mocap, slice) else ids[:m]
            data.mocap_pos[sl, :2] = self.xy[:m]
            data.mocap_quat[sl, 0], data.mocap_quat[sl, 3] = np.cos(half), np.sin(half)
        else:
            a = np.flatnonzero(self.active[:m])
            data.mocap_pos[ids[a], :2] = self.xy[a]
            data.mocap_quat[ids[a], 0], data.mocap_quat[ids[a], 3] = np.cos(half[a]), np.sin(half[a])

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
        step_vehicles(self, dt, ego_xy, ego_yaw, ego_speed, pedestrian_positions)
