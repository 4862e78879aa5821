"""Pedestrians: mocap capsules walking along sidewalks, crossing at crosswalks and (seeded) jaywalking.

A sidewalk runs along each side of a road, `road.right_width` / `left_width` + sidewalk / 2 from the road's
centreline (resampled every metre). Walkers move at a constant speed and turn round at road ends; what
happens next (an end, a crosswalk, a jaywalk attempt drawn from an exponential clock) is an *event* with a
known time, so a normal step is one position update for everyone. Crossing walks straight over to the
other sidewalk, then walks on there. At a crosswalk on a signalised junction's approach a walker waits
on the sidewalk until that approach's light is red (its cars are held), then crosses, vehicle clearance
permitting. Scenario scripts can place a pedestrian anywhere and make it cross between two points after a
delay.
"""

from __future__ import annotations

import bisect
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache

import mujoco
import numpy as np

from covlm_mj.sim.traffic.config import TrafficConfig
from covlm_mj.sim.traffic.lights import RED, TrafficLights
from covlm_mj.sim.traffic.manager import PARK_Z, PEDESTRIAN_PREFIX, mocap_ids, mocap_index
from covlm_mj.sim.traffic.pedestrian_kernels import walk_sidewalks
from covlm_mj.towns.geometry import Polyline
from covlm_mj.towns.network import RoadNetwork
from covlm_mj.towns.registry import Town

WALK, CROSS, STAND, WAIT = 0, 1, 2, 3  # modes; all but WALK are off the sidewalk (obstacles for cars)
SIDEWALK_Z = 0.15  # kerb height (SceneConfig.sidewalk_z)
PREDICT_S = 1.0  # crossing pedestrians are also reported where they will be this many seconds ahead
END_MARGIN = 4.0  # m: no jaywalking this close to a road's end, nor 8 m from a crosswalk
SIGNAL_REACH_M = 25.0  # a crosswalk this close to a light's stop line on its road walks on that light


@dataclass
class Sidewalks:
    """All sidewalks of a town: 1 m resampled polylines concatenated, crosswalk positions per sidewalk."""

    lines: list[Polyline]
    road: list[str]
    pair: list[int]  # the sidewalk on the road's other side
    crosswalks: list[list[float]]  # sorted arc lengths of the crosswalks along each sidewalk
    pts: np.ndarray  # (T, 2)
    dpts: np.ndarray  # (T, 2) to the next point (0 at each sidewalk's end)
    off: np.ndarray  # (S,) first point of each sidewalk
    kmax: np.ndarray  # (S,) segments - 1
    inv_ds: np.ndarray  # (S,) 1 / segment length
    length: np.ndarray  # (S,)


@lru_cache(maxsize=8)
def sidewalks(network: RoadNetwork) -> Sidewalks:
    """The (cached) sidewalk table of a town's road network: for towns given lane by lane (OpenDRIVE
    imports) their own sidewalk strips, else one sidewalk beside each side of every road."""
    lines, roads, pair, cws = [], [], [], []
    for rid, sides in _road_sidewalks(network):
        cl = network.roads[rid].centerline
        marks = [cw.s if cw.s >= 0 else cl.length + cw.s for cw in network.spec.crosswalks if cw.road == rid]
        first = len(lines)
        for line in sides:
            lines.append(line)
            roads.append(rid)
            cws.append(sorted(line.project(cl.point_at(s)).s for s in marks))
        pair += [first + len(sides) - 1 - k for k in range(len(sides))]  # the one across (or itself)
    if not lines:  # a town without sidewalks (a highway map): no walkers, nothing to index
        z, zi = np.zeros(0), np.zeros(0, np.intp)
        return Sidewalks([], [], [], [], np.zeros((0, 2)), np.zeros((0, 2)), zi, zi, z, z)
    pts = [ln.points for ln in lines]
    p = np.vstack(pts)
    dp = np.zeros_like(p)
    dp[:-1] = np.diff(p, axis=0)
    off = np.cumsum([0] + [len(x) for x in pts[:-1]])
    dp[np.asarray([*off[1:], len(p)], np.intp) - 1] = 0.0
    nseg = np.asarray([len(ln.points) - 1 for ln in lines], np.intp)
    length = np.asarray([ln.length for ln in lines])
    return Sidewalks(
        lines, roads, pair, cws, p, dp, np.asarray(off, np.intp), nseg - 1, nseg / length, length
    )


def _road_sidewalks(network: RoadNetwork) -> list[tuple[str, list[Polyline]]]:
    """Per road, its right and left sidewalk centre lines (1 m resampled; one or none where a road has no
    sidewalk on a side). Lane-given roads keep their outermost sidewalk strip on each side: their reference
    line need not be the carriageway's centre (lane offsets, shoulders, parking lanes)."""
    strips = {lr.id: lr.lanes for lr in network.spec.lane_roads if lr.junction is None}
    out = []
    for rid, road in network.roads.items():
        if rid in strips:
            walks = [st for st in strips[rid] if st.kind == "sidewalk"]
            outer = [
                max((st for st in walks if (st.id < 0) == right), key=lambda st: abs(st.id), default=None)
                for right in (True, False)
            ]
            sides = [Polyline(np.array(st.center)).resample(1.0) for st in outer if st is not None]
        elif road.sidewalk > 0:
            cl = road.centerline
            offsets = (-(road.right_width + road.sidewalk / 2), road.left_width + road.sidewalk / 2)
            sides = [cl.offset(d).resample(1.0) for d in offsets]
        else:
            sides = []
        if sides:
            out.append((rid, sides))
    return out


class PedestrianManager:
    """The pedestrians of a world: seeded spawns on sidewalks, walking, crossing, scripted crossings."""

    def __init__(self, model: mujoco.MjModel, town: Town, cfg: TrafficConfig | None = None):
        self.cfg = cfg or TrafficConfig()
        self.p = self.cfg.pedestrian_params
        self.town, self.w = town, sidewalks(town.network)
        self.mocap_ids = mocap_ids(model, PEDESTRIAN_PREFIX)
        self._mocap = mocap_index(self.mocap_ids)
        self.pool = n = len(self.mocap_ids)
        self.pos = np.zeros((n, 3))  # what `write` copies into mocap_pos
        self.xy = self.pos[:, :2]
        self.lights: TrafficLights | None = None
        self._crosswalk_light: list[np.ndarray] = [np.full(len(c), -1) for c in self.w.crosswalks]
        self.reset(np.random.default_rng(0), 0)

    def attach_lights(self, lights: TrafficLights) -> None:
        """Walk on `lights`: a crosswalk near a light's stop line on the same road waits for its red."""
        self.lights = lights
        if not lights.enabled:
            return
        net, plan = self.town.network, lights.plan
        stops = []  # (road, stop line xy, head) of every guarded lane's approach
        for lane in np.flatnonzero(plan.lane_head >= 0).tolist():
            start = net.lanes[lane].centerline.points[0]
            for pred in net.lanes[lane].predecessors:
                if net.lanes[pred].road is not None:
                    stops.append((net.lanes[pred].road, start, int(plan.lane_head[lane])))
        for sw, marks in enumerate(self.w.crosswalks):
            line = self.w.lines[sw]
            for j, mark in enumerate(marks):
                xy = line.point_at(mark)
                near = [(float(np.hypot(*(xy - p))), h) for r, p, h in stops if r == self.w.road[sw]]
                near = [d_h for d_h in near if d_h[0] < SIGNAL_REACH_M]
                if near:
                    self._crosswalk_light[sw][j] = min(near)[1]

    def reset(self, rng: np.random.Generator, n_pedestrians: int | None = None) -> None:
        """Parks every slot, then spawns `n_pedestrians` (default: the config's count) on random sidewalks."""
        n, w = self.pool, self.w
        want = self.cfg.counts_in(self.town.network)[1] if n_pedestrians is None else n_pedestrians
        if want > n:
            raise ValueError(
                f"{want} pedestrians asked for; the model's pool has {n} (see add_traffic_bodies)"
            )
        self.rng = np.random.default_rng(int(rng.integers(0, 2**63 - 1)))
        self.active, self.mode = np.zeros(n, bool), np.full(n, STAND)
        self.sw, self.s, self.rate, self.speed = np.zeros(n, np.intp), np.zeros(n), np.zeros(n), np.ones(n)
        self.c_off, self.c_kmax, self.c_inv = np.zeros(n, np.intp), np.zeros(n, np.intp), np.ones(n)
        self.p0, self.p1, self.prog, self.span = np.zeros((n, 2)), np.zeros((n, 2)), np.zeros(n), np.ones(n)
        self.after = [None] * n  # (sidewalk, s) where a crossing ends, or None: the nearest sidewalk
        self.wait_light = np.full(n, -1)  # the light a walker waits for at a crosswalk (-1: none)
        self.wait_dir = np.ones(n)  # the direction it walked in before it stopped to wait
        self.t_event, self.t_jay, self.t_start, self.time = (
            np.full(n, np.inf),
            np.full(n, np.inf),
            np.zeros(n),
            0.0,
        )
        self.pos[:] = (0.0, 0.0, PARK_Z)
        self.pos[:, 0] = np.arange(n)
        self._m, self._off, self._next, self._still, self._waiting = 0, 0, np.inf, False, 0
        if want and len(w.length):
            sw = self.rng.choice(len(w.length), size=want, p=w.length / w.length.sum())
            s = self.rng.uniform(0.0, 1.0, want) * w.length[sw]
            d = np.where(self.rng.random(want) < 0.5, -1.0, 1.0)
            v = self.rng.uniform(*self.p.speed, want)
            for i in range(want):
                self.spawn(int(sw[i]), float(s[i]), float(d[i]), float(v[i]))

    # --- scenario controls -----------------------------------------------------------------------
    def spawn(self, sidewalk: int, s: float, direction: float = 1.0, speed: float | None = None) -> int:
        """Activates a free slot walking on `sidewalk` from arc length s; returns the slot."""
        free = np.flatnonzero(~self.active)
        if not len(free):
            raise ValueError(f"all {self.pool} pedestrian slots are in use")
        i = int(free[0])
        self.active[i], self._m = True, max(self._m, i + 1)
        self.speed[i] = self.rng.uniform(*self.p.speed) if speed is None else speed
        self._jay_clock(i)
        self._walk(i, sidewalk, s, 1.0 if direction >= 0 else -1.0)
        return i

    def remove(self, i: int) -> None:
        """Parks pedestrian i (frees its slot)."""
        self.active[i] = False
        self._set_mode(i, STAND)
        self.pos[i] = (float(i), 0.0, PARK_Z)

    def place(self, i: int, xy, standing: bool = True) -> None:
        """Puts pedestrian i at xy: standing there (an obstacle for cars) or on the nearest sidewalk."""
        self.active[i], self._m = True, max(self._m, i + 1)
        self.xy[i] = xy
        self._set_mode(i, STAND) if standing else self._rejoin(i)

    def cross_at(self, i: int, start, end, delay: float = 0.0, speed: float | None = None) -> None:
        """Pedestrian i waits at `start` for `delay` s, then walks straight to `end` and joins the sidewalk
        nearest to it (or stands there)."""
        self.place(i, start)
        if speed is not None:
            self.speed[i] = speed
        self.p0[i], self.p1[i] = start, end
        self.prog[i], self.span[i] = 0.0, max(float(np.hypot(*(np.subtract(end, start)))), 1e-6)
        self.t_start[i], self.after[i] = self.time + delay, None
        self._set_mode(i, WAIT)

    def crossing_points(self, road: str, s: float, from_left: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """(start, end): the two sidewalk centres across `road` at arc length s (from the right side)."""
        r = self.town.network.roads[road]
        p, h = r.centerline.point_at(s), float(r.centerline.heading_at(s))
        n = np.array([-np.sin(h), np.cos(h)])
        a, b = p - n * (r.right_width + r.sidewalk / 2), p + n * (r.left_width + r.sidewalk / 2)
        return (b, a) if from_left else (a, b)

    def velocities(self) -> np.ndarray:
        """(pool, 2) velocities (m/s): along the sidewalk, across while crossing, zero when standing."""
        w, m = self.w, self._m
        vel = np.zeros((self.pool, 2))
        idx = self.c_off[:m] + np.minimum((self.s[:m] * self.c_inv[:m]).astype(np.intp), self.c_kmax[:m])
        d = w.dpts[idx] if len(w.pts) else np.zeros((m, 2))
        norm = np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-9)
        vel[:m] = d * (self.rate[:m] / norm)[:, None] * (self.mode[:m] == WALK)[:, None]
        c = np.flatnonzero(self.mode[:m] == CROSS)
        vel[c] = (self.p1[c] - self.p0[c]) * (self.speed[c] / self.span[c])[:, None]
        return vel

    def states(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(slots, positions (N, 2), velocities (N, 2), off-sidewalk mask) of the active pedestrians."""
        i = np.flatnonzero(self.active)
        return i, self.xy[i].copy(), self.velocities()[i], self.mode[i] != WALK

    def road_positions(self) -> np.ndarray | None:
        """Positions of pedestrians off the sidewalks, and where crossing ones will be in PREDICT_S s."""
        if not self._off:
            return None
        m = self._m
        i = ((self.mode[:m] != WALK) & self.active[:m]).nonzero()[0]
        c = i[self.mode[i] == CROSS]
        ahead = self.xy[c] + (self.p1[c] - self.p0[c]) * (self.speed[c] * PREDICT_S / self.span[c])[:, None]
        return np.concatenate([self.xy[i], ahead])

    # --- per step ------------------------------------------------------------------------------
    def step(self, dt: float, vehicle_xy: np.ndarray | Callable[[], np.ndarray] | None = None) -> None:
        """Advances the pedestrians by dt. No crossing starts within `clearance` of a vehicle: `vehicle_xy`
        (N, 2) are the cars and the ego, or a callable returning them (called only when needed)."""
        m, w = self._m, self.w
        self.time += dt
        if not m:
            return
        walk_sidewalks(
            self.s, self.rate, self.c_inv, self.c_kmax, self.c_off, w.pts, w.dpts, self.xy, self.mode,
            self.active, m, dt, self._still,
        )  # fmt: skip
        if self.time >= self._next:
            self._events(vehicle_xy)
        if self._waiting:
            self._walk_on_red(vehicle_xy)
        if self._off:
            self._step_off_sidewalk(dt)

    def _events(self, vehicle_xy) -> None:
        w, m = self.w, self._m
        for i in np.flatnonzero(self.t_event[:m] <= self.time + 1e-9).tolist():
            sw, s = int(self.sw[i]), float(self.s[i])
            if s >= w.length[sw] - 1e-6 or s <= 1e-6:  # a road end: turn round
                self._walk(i, sw, min(max(s, 0.0), float(w.length[sw])), -np.sign(self.rate[i]))
            elif self.rng.random() < self.p.crosswalk_prob:  # at a crosswalk
                self._cross(i, vehicle_xy, jaywalk=False)
            else:
                self._walk(i, sw, s + np.sign(self.rate[i]) * 1e-3, np.sign(self.rate[i]))
        for i in np.flatnonzero(self.t_jay[:m] <= self.time).tolist():
            self._jay_clock(i)
            if self.mode[i] == WALK:
                self._cross(i, vehicle_xy, jaywalk=True)
        self._update_next()

    def _walk_on_red(self, vehicle_xy) -> None:
        """Walkers waiting at a signalised crosswalk cross once their light is red."""
        waiting = np.flatnonzero(self.wait_light[: self._m] >= 0)
        for i in waiting[self.lights.head_state[self.wait_light[waiting]] == RED].tolist():
            self.wait_light[i] = -1
            self._waiting -= 1
            self.rate[i] = self.speed[i] * self.wait_dir[i]
            self._cross(i, vehicle_xy, jaywalk=False)

    def _signal_of(self, sw: int, s: float) -> int:
        """The light of the crosswalk at arc length s of sidewalk sw (-1: none, or no crosswalk there)."""
        marks = self.w.crosswalks[sw]
        if self.lights is None or not self.lights.enabled or not marks:
            return -1
        j = int(np.argmin(np.abs(np.asarray(marks) - s)))
        return int(self._crosswalk_light[sw][j]) if abs(marks[j] - s) < 1.0 else -1

    def _step_off_sidewalk(self, dt: float) -> None:
        m = self._m
        mode = self.mode[:m]
        for i in ((mode == WAIT) & (self.t_start[:m] <= self.time)).nonzero()[0].tolist():
            self._set_mode(i, CROSS)
        c = (mode == CROSS).nonzero()[0]
        if not len(c):
            return
        self.prog[c] += self.speed[c] * dt
        f = np.minimum(self.prog[c] / self.span[c], 1.0)
        self.xy[c] = self.p0[c] + (self.p1[c] - self.p0[c]) * f[:, None]
        for i in c[f >= 1.0].tolist():
            if self.after[i] is not None:
                sw, s = self.after[i]
                self._walk(i, sw, s, np.sign(self.rate[i]) or 1.0)
            else:
                self._rejoin(i)

    def _cross(self, i: int, vehicle_xy, jaywalk: bool) -> None:
        """Starts crossing to the other sidewalk from where pedestrian i is (if clear of vehicles)."""
        w, sw, s = self.w, int(self.sw[i]), float(self.s[i])
        direction = float(np.sign(self.rate[i]) or 1.0)
        light = -1 if jaywalk else self._signal_of(sw, s)
        if light >= 0 and self.lights.head_state[light] != RED:
            self.wait_light[i], self.wait_dir[i] = light, direction
            self.rate[i], self.t_event[i] = 0.0, np.inf  # wait at the kerb
            self._waiting += 1
            self._update_next()
            return
        if jaywalk:
            marks = w.crosswalks[sw]
            if not END_MARGIN < s < w.length[sw] - END_MARGIN or any(abs(c - s) < 8.0 for c in marks):
                return
        other = w.pair[sw]
        a = self.xy[i].copy()
        proj = w.lines[other].project(a)
        b = w.lines[other].point_at(proj.s)
        vxy = vehicle_xy() if callable(vehicle_xy) else vehicle_xy
        if vxy is not None and len(vxy):
            ab = b - a
            t = np.clip(((vxy - a) @ ab) / max(float(ab @ ab), 1e-9), 0.0, 1.0)
            if np.min(np.hypot(*(vxy - a - t[:, None] * ab).T)) < self.p.clearance:
                if not jaywalk:  # walk on past the crosswalk
                    self._walk(i, sw, s + direction * 1e-3, direction)
                return
        self.p0[i], self.p1[i], self.prog[i], self.span[i] = a, b, 0.0, max(float(np.hypot(*(b - a))), 1e-6)
        self.after[i] = (other, float(proj.s))
        self.t_event[i] = np.inf
        self._set_mode(i, CROSS)

    def _walk(self, i: int, sw: int, s: float, direction: float) -> None:
        """Pedestrian i walks on sidewalk sw from s; schedules its next end or crosswalk event."""
        w = self.w
        self.sw[i], self.s[i], self.rate[i] = sw, s, direction * self.speed[i]
        self.c_off[i], self.c_kmax[i], self.c_inv[i] = w.off[sw], w.kmax[sw], w.inv_ds[sw]
        marks = w.crosswalks[sw]
        if direction > 0:
            k = bisect.bisect_right(marks, s)
            target = marks[k] if k < len(marks) else float(w.length[sw])
        else:
            k = bisect.bisect_left(marks, s)
            target = marks[k - 1] if k > 0 else 0.0
        self.t_event[i] = self.time + abs(target - s) / max(self.speed[i], 1e-6)
        self._set_mode(i, WALK)
        self.xy[i] = w.pts[w.off[sw] + min(int(s * w.inv_ds[sw]), int(w.kmax[sw]))]

    def _jay_clock(self, i: int) -> None:
        rate = self.p.jaywalk_rate
        self.t_jay[i] = self.time + (self.rng.exponential(1.0 / rate) if rate > 0 else np.inf)

    def _rejoin(self, i: int) -> None:
        """Back to walking on the nearest sidewalk point (within 3 m), else standing where it is."""
        w = self.w
        d = np.hypot(*(w.pts - self.xy[i]).T) if len(w.pts) else np.zeros(0)
        k = int(np.argmin(d)) if len(d) else -1
        if k < 0 or d[k] > 3.0:
            self._set_mode(i, STAND)
            return
        sw = int(np.searchsorted(w.off, k, side="right") - 1)
        self._walk(i, sw, float(k - w.off[sw]) / w.inv_ds[sw], np.sign(self.rate[i]) or 1.0)

    def _set_mode(self, i: int, mode: int) -> None:
        if self.wait_light[i] >= 0:  # a scenario moved a waiting walker: it waits no more
            self.wait_light[i] = -1
            self._waiting -= 1
        self.mode[i] = mode
        self.pos[i, 2] = self.p.height / 2 + (SIDEWALK_Z if mode == WALK else 0.0)
        if mode != WALK:
            self.rate[i], self.t_event[i] = 0.0, np.inf
        self._off = int(np.count_nonzero((self.mode != WALK) & self.active))
        self._still = self._off or not self.active[: self._m].all()
        self._update_next()

    def _update_next(self) -> None:
        m = self._m
        self._next = float(min(self.t_event[:m].min(), self.t_jay[:m].min())) if m else np.inf

    def write(self, data: mujoco.MjData) -> None:
        """Copies the pedestrians' positions into mocap_pos (capsules upright: the quaternion is fixed)."""
        data.mocap_pos[self._mocap] = self.pos
