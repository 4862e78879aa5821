"""What on the route ahead makes the ego slow down or stop, from privileged state: the leaders in its path
(vehicles, pedestrians, parked cars) and the stop line of a red or yellow light, as bumper gaps and speeds.

The expert driver keeps its distance from them (`covlm_mj.env.drivers.expert`); the hazard-aware reward
(`RewardConfig.hazard_speed`) targets the speed from which the ego can still stop short of the nearest one
(as Roach's reward does in CARLA). The policy never reads them.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from covlm_mj.env.route_lights import RouteLights
from covlm_mj.env.surroundings import EGO_HALF_LENGTH, EGO_HALF_WIDTH, project_points, surroundings
from covlm_mj.semantics import SemanticClass
from covlm_mj.towns.signals import GREEN, YELLOW

#: A `covlm_mj.env.driving_env.DrivingEnv` (typed loosely: that module imports this one).
DrivingEnv = Any

HAZARD_LOOK_M = 50.0  # route length ahead searched for leaders and lights
CORRIDOR_MARGIN_M = 0.5  # added to both half widths: what counts as "in the path"
PEDESTRIAN_MARGIN_M = 1.0  # pedestrians move sideways: a wider corridor
STOP_BEFORE_M = 1.5  # where the ego's front stops before a stop line
YELLOW_DECEL = 3.0  # m/s^2: a yellow light is a hazard only if the ego can stop for it at this braking


def in_path(lat: np.ndarray, across: np.ndarray, margin: np.ndarray | float) -> np.ndarray:
    """Which projected objects overlap the ego's corridor along the route."""
    return np.abs(lat) < across + EGO_HALF_WIDTH + margin


def leader_gaps(
    s: np.ndarray, along: np.ndarray, v_along: np.ndarray, path: np.ndarray, s_ego: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Bumper gaps (m) and forward speeds (m/s, >= 0) of the objects in the path ahead of the ego's
    centre, with their indices."""
    ahead = np.flatnonzero(path & (s - along > s_ego))
    gaps = s[ahead] - along[ahead] - s_ego - EGO_HALF_LENGTH
    return gaps, np.maximum(v_along[ahead], 0.0), ahead


def light_gap(
    lights: RouteLights, s_ego: float, v: float, look_m: float, stop_before_m: float = STOP_BEFORE_M
) -> float | None:
    """The gap to the stop point `stop_before_m` before the next stop line whose light is red, or yellow
    with room to stop at YELLOW_DECEL; None to go (green, no light, or a line the front has passed)."""
    light = lights.ahead(s_ego, look_m)
    if light is None or light.state == GREEN or light.distance_m < 0.0:
        return None
    gap = light.distance_m - stop_before_m
    if light.state == YELLOW and v * v / (2 * YELLOW_DECEL) > gap + 0.5:
        return None  # too close to stop comfortably: drive on through the yellow
    return max(gap, 0.0)


def hazard_speed_kmh(env: DrivingEnv, decel: float, margin_m: float) -> float:
    """The speed (km/h) from which the ego stops `margin_m` short of the nearest hazard braking at `decel`
    (plus the hazard's own forward speed); inf when nothing in the path or at a light holds it. Static
    obstacles (cones, barriers) are left out: the lane is passed beside them."""
    t = env.tracker
    s_ego = t.s
    v = max(env.speed_kmh / 3.6, 0.0)
    gaps, speeds = [], []
    gap = light_gap(env.route_lights, s_ego, v, HAZARD_LOOK_M)
    if gap is not None:
        gaps.append(gap), speeds.append(0.0)
    objects = surroundings(env)
    users = objects.kind != SemanticClass.STATIC_OBSTACLE  # vehicles, parked cars, pedestrians
    if users.any():
        k = np.flatnonzero(users)
        s, lat, along, across, v_along = project_points(
            objects.xy[k], objects.heading[k], objects.half_length[k], objects.half_width[k],
            objects.velocity[k], t.route.waypoints, t.route.s, s_ego - 5.0, s_ego + HAZARD_LOOK_M,
        )  # fmt: skip
        walker = objects.kind[k] == SemanticClass.PEDESTRIAN
        margin = np.where(walker, PEDESTRIAN_MARGIN_M, CORRIDOR_MARGIN_M)
        g, sp, _ = leader_gaps(s, along, v_along, in_path(lat, across, margin), s_ego)
        gaps += g.tolist()
        speeds += sp.tolist()
    if not gaps:
        return math.inf
    room = np.maximum(np.asarray(gaps) - margin_m, 0.0)
    return float(np.min(np.asarray(speeds) + np.sqrt(2.0 * decel * room))) * 3.6
