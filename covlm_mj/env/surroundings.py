"""What is around the ego, from privileged state: every road user and obstacle as one set of arrays, and
their positions relative to the ego's route ahead. The expert driver and the stuck-cause and collision
records read it; the policy never does.

Objects: active NPC vehicles (oriented boxes, speed along their heading, how long they stood still),
cars parked by a scenario, pedestrians (velocity vectors) and static obstacles (cones, barriers: discs).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from covlm_mj.semantics import SemanticClass
from covlm_mj.sim.scenarios.base import PARKED_PREFIX, VEHICLE_SIZE
from covlm_mj.sim.traffic.manager import PARK_Z, mocap_ids

#: The functions take a `covlm_mj.env.driving_env.DrivingEnv` (typed loosely: that module imports this one).
DrivingEnv = Any

EGO_HALF_LENGTH = 2.25  # m, CarConfig's default 4.5 m body
EGO_HALF_WIDTH = 0.9
PED_RADIUS = 0.3
STATIC_RANGE_M = 80.0  # static obstacles farther than this from the ego are left out


@dataclass(frozen=True)
class Surroundings:
    """N objects: class, footprint, motion; `still_s` is how long each stood still (NaN: unknown)."""

    kind: np.ndarray  # (N,) SemanticClass ids
    xy: np.ndarray  # (N, 2) world position (m)
    heading: np.ndarray  # (N,) rad
    velocity: np.ndarray  # (N, 2) m/s
    half_length: np.ndarray  # (N,) m, along `heading`
    half_width: np.ndarray  # (N,) m
    still_s: np.ndarray  # (N,) s

    def __len__(self) -> int:
        return len(self.kind)


def surroundings(env: DrivingEnv) -> Surroundings:
    """Every object of the env's world that the ego can hit (static obstacles within 80 m)."""
    parts: list[tuple] = []
    x, y, _ = env.ego_pose
    users = env.road_users
    if users is not None:
        tm = users.vehicles
        i = np.flatnonzero(tm.active)
        h, v = tm.state.heading_rad[i], tm.state.speed_mps[i]
        vel = np.column_stack([np.cos(h) * v, np.sin(h) * v])
        hl, hw = tm.state.half_length_m[i], tm.state.half_width_m[i]
        parts.append((SemanticClass.VEHICLE, tm.xy[i], h, vel, hl, hw, tm.still_for_s[i]))
        slots, pxy, pvel, _ = users.pedestrians.states()
        n = len(slots)
        heading = np.arctan2(pvel[:, 1], pvel[:, 0]) if n else np.zeros(0)
        r = np.full(n, PED_RADIUS)
        parts.append((SemanticClass.PEDESTRIAN, pxy, heading, pvel, r, r, np.full(n, np.nan)))
    parts.append(_parked_cars(env))
    near = np.hypot(*(env.static_obstacles - (x, y)).reshape(-1, 2).T) < STATIC_RANGE_M
    half = env.static_obstacle_half_size[near]
    n = int(np.count_nonzero(near))
    heading, zeros = env.static_obstacle_heading[near], np.zeros(n)
    obstacles = (env.static_obstacles[near], heading, np.zeros((n, 2)), half[:, 0], half[:, 1], zeros)
    parts.append((SemanticClass.STATIC_OBSTACLE, *obstacles))
    return Surroundings(
        kind=np.concatenate([np.full(len(p[1]), int(p[0]), np.int8) for p in parts]),
        xy=np.concatenate([np.asarray(p[1], float).reshape(-1, 2) for p in parts]),
        heading=np.concatenate([p[2] for p in parts]),
        velocity=np.concatenate([np.asarray(p[3], float).reshape(-1, 2) for p in parts]),
        half_length=np.concatenate([p[4] for p in parts]),
        half_width=np.concatenate([p[5] for p in parts]),
        still_s=np.concatenate([np.asarray(p[6], float) for p in parts]),
    )


def _parked_cars(env: DrivingEnv) -> tuple:
    """Cars a scenario parked (mocap bodies above the parking depth), standing still."""
    ids = mocap_ids(env.world.model, PARKED_PREFIX)
    pos = env.world.data.mocap_pos[ids] if len(ids) else np.zeros((0, 3))
    quat = env.world.data.mocap_quat[ids] if len(ids) else np.zeros((0, 4))
    up = pos[:, 2] > PARK_Z / 2
    pos, quat = pos[up], quat[up]
    h = 2.0 * np.arctan2(quat[:, 3], quat[:, 0])
    n = len(pos)
    length, width, _ = VEHICLE_SIZE
    hl, hw = np.full(n, length / 2), np.full(n, width / 2)
    return SemanticClass.VEHICLE, pos[:, :2], h, np.zeros((n, 2)), hl, hw, np.full(n, np.nan)


def project_points(
    xy: np.ndarray,
    heading: np.ndarray,
    half_length: np.ndarray,
    half_width: np.ndarray,
    velocity: np.ndarray,
    waypoints: np.ndarray,
    route_s: np.ndarray,
    s_from: float,
    s_to: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Footprints (centre, heading, half sizes, velocity) relative to the route between s_from and s_to:
    (route arc length of each centre's nearest point, lateral offset (left +), half extent along and across
    the route, speed along it). An object nearest to no segment of that window gets s = NaN."""
    n = len(xy)
    lo = max(int(np.searchsorted(route_s, s_from, side="right")) - 1, 0)
    hi = min(int(np.searchsorted(route_s, s_to, side="right")) + 1, len(route_s))
    if hi - lo < 2 or not n:
        nan = np.full(n, np.nan)
        return nan, nan, nan, nan, nan
    a, b = waypoints[lo : hi - 1], waypoints[lo + 1 : hi]
    seg = b - a
    seg_len = np.maximum(np.hypot(seg[:, 0], seg[:, 1]), 1e-9)
    u = seg / seg_len[:, None]
    rel = xy[:, None, :] - a[None]  # (N, S, 2)
    lo_t, hi_t = np.zeros(len(seg)), seg_len.copy()
    lo_t[0], hi_t[-1] = -np.inf, np.inf  # beyond the window's ends: projected, then dropped by s
    t = np.clip((rel * u[None]).sum(-1), lo_t[None], hi_t[None])
    off = rel - t[..., None] * u[None]
    k = (off * off).sum(-1).argmin(axis=1)
    rows = np.arange(n)
    s = route_s[lo + k] + t[rows, k]
    uk, r = u[k], rel[rows, k]
    lateral = uk[:, 0] * r[:, 1] - uk[:, 1] * r[:, 0]
    rel_h = heading - np.arctan2(uk[:, 1], uk[:, 0])
    c, sn = np.abs(np.cos(rel_h)), np.abs(np.sin(rel_h))
    along = c * half_length + sn * half_width
    across = sn * half_length + c * half_width
    s[(s < s_from) | (s > s_to)] = np.nan
    return s, lateral, along, across, (velocity * uk).sum(-1)


STUCK_LOOK_M = 20.0  # what stands within this distance ahead of the ego's front is "what was ahead"
JUNCTION_NEAR_M = 15.0  # the ego counts as at a junction this close to (or on) a junction lane
QUEUE_STILL_S = 10.0  # a vehicle ahead that stood still this long: a queue or a deadlock


def stuck_cause(env: DrivingEnv) -> dict[str, Any]:
    """What was ahead when the ego stopped: the nearest object in its corridor within `STUCK_LOOK_M`
    (class, bumper gap, whether it stood still and how long), whether the ego was at a junction, and a
    label for the table of causes."""
    t = env.tracker
    route, s_ego = t.route, t.s
    objects = surroundings(env)
    cause: dict[str, Any] = {"ahead": "none", "gap_m": None, "ahead_speed_mps": None, "ahead_still_s": None}
    if len(objects):
        s, lat, along, across, v_along = project_points(
            objects.xy, objects.heading, objects.half_length, objects.half_width,
            objects.velocity, route.waypoints, route.s, s_ego - 5.0, s_ego + STUCK_LOOK_M + 10.0,
        )  # fmt: skip
        gap = s - along - s_ego - EGO_HALF_LENGTH
        on_path = (np.abs(lat - t.deviation) < across + EGO_HALF_WIDTH + 0.5) & (gap > -1.0)
        on_path &= gap < STUCK_LOOK_M
        if on_path.any():
            i = int(np.flatnonzero(on_path)[np.argmin(gap[on_path])])
            still = float(objects.still_s[i])
            cause.update(
                ahead=SemanticClass(int(objects.kind[i])).name.lower(),
                gap_m=round(float(gap[i]), 2),
                ahead_speed_mps=round(float(np.hypot(*objects.velocity[i])), 2),
                ahead_still_s=None if np.isnan(still) else round(still, 1),
            )
    cause["at_junction"] = _near_junction(env)
    cause["label"] = stuck_label(cause)
    return cause


def stuck_label(cause: dict[str, Any]) -> str:
    """One of the cause table's rows: what held the ego (the policy's own doing when nothing did)."""
    ahead, still = cause["ahead"], cause.get("ahead_still_s")
    if ahead == "vehicle":
        queued = still is not None and still >= QUEUE_STILL_S
        return "queued behind a stopped vehicle" if queued else "vehicle"
    if ahead in ("pedestrian", "static_obstacle"):
        return ahead.replace("static_", "")
    return "nothing ahead, at a junction" if cause["at_junction"] else "nothing ahead"


def _near_junction(env: DrivingEnv) -> bool:
    """Whether the ego is on a junction lane or within JUNCTION_NEAR_M of the next one on its route."""
    t = env.tracker
    route = t.route
    net = env.town.network
    j = int(np.searchsorted(route.s, t.s + JUNCTION_NEAR_M))
    for k in np.unique(route.lanes[t.index : j + 1]).tolist():
        junction = net.lanes[k].junction
        if junction is not None and net.junctions[junction].kind not in ("bend", "dead_end"):
            return True
    return False


def contact_side(env: DrivingEnv, point: np.ndarray) -> str:
    """Where on the ego a contact point lies: `front` or `rear` past the body's middle half lengthwise,
    else `left` or `right`."""
    x, y, yaw = env.ego_pose
    dx, dy = float(point[0]) - x, float(point[1]) - y
    along = math.cos(yaw) * dx + math.sin(yaw) * dy
    across = -math.sin(yaw) * dx + math.cos(yaw) * dy
    if abs(along) > EGO_HALF_LENGTH / 2:
        return "front" if along > 0 else "rear"
    return "left" if across > 0 else "right"


def collision_record(env: DrivingEnv, point: np.ndarray | None) -> dict[str, Any]:
    """How a collision ending happened: where on the ego the contact was, whether at a junction, and the
    speed of the object of the hit class nearest the contact point (None for terrain or when unknown)."""
    record: dict[str, Any] = {"side": None, "at_junction": _near_junction(env), "other_speed_kmh": None}
    if point is None:
        return record
    record["side"] = contact_side(env, point)
    objects = surroundings(env)
    hit = env.collision
    same = objects.kind == (int(hit) if hit is not None else -1)
    if same.any():
        i = np.flatnonzero(same)[np.argmin(np.hypot(*(objects.xy[same] - point[:2]).T))]
        record["other_speed_kmh"] = round(float(np.hypot(*objects.velocity[i])) * 3.6, 1)
    return record
