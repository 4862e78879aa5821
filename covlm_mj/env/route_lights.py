"""The traffic lights on the ego's route: where its stop lines are, which light is next, and red-light runs.

A light guards the entry of lanes (`covlm_mj.towns.signals`); on a route, each such lane's start is a stop
line at an arc length of the route. The ego runs a red light when its front bumper crosses a stop line
while that line's light is red (CARLA's leaderboard counts the same event: the ego's front entering a
junction lane past a red light's stop line). Yellow is not an infraction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from covlm_mj.sim.traffic.lights import TrafficLights
from covlm_mj.towns.network import RoadNetwork
from covlm_mj.towns.routing import Route
from covlm_mj.towns.signals import GREEN, RED, STATE_NAMES


@dataclass(frozen=True)
class LightAhead:
    """The next light on the route: its index in the plan, state, and the distance from the ego's front
    bumper to its stop line (m, negative once past)."""

    head: int
    state: int
    distance_m: float
    xy: tuple[float, float]

    @property
    def state_name(self) -> str:
        """ "green", "yellow" or "red"."""
        return STATE_NAMES[self.state]


class RouteLights:
    """The stop lines of one route (built at reset) and the red lights the ego ran on it."""

    def __init__(self, route: Route, network: RoadNetwork, lights: TrafficLights | None, front_m: float):
        """`front_m`: distance from the ego's reference point (its footprint centre) to its front bumper."""
        self.lights, self.front_m = lights, front_m
        stops, heads, lanes = [], [], []
        if lights is not None and lights.enabled:
            lane_head = lights.plan.lane_head
            change = np.flatnonzero(np.diff(route.lanes) != 0) + 1
            for i in change.tolist():
                lane = int(route.lanes[i])
                if lane_head[lane] < 0:
                    continue
                start = network.lanes[lane].centerline.points[0]
                back = float(np.hypot(*(route.waypoints[i] - start)))
                stops.append(max(float(route.s[i]) - back, float(route.s[i - 1])))
                heads.append(int(lane_head[lane]))
                lanes.append(lane)
        self.stop_s = np.array(stops, float)
        self.heads = np.array(heads, np.int64)
        self.lanes = np.array(lanes, np.int64)
        self.red_runs = 0
        self._front = -math.inf

    def start(self, s: float) -> None:
        """The ego's arc length at the episode's start (lines behind its front are not crossings)."""
        self._front = s + self.front_m
        self.red_runs = 0

    def update(self, s: float) -> bool:
        """After a step, with the ego's new arc length `s`: True when its front crossed a red stop line."""
        front, before = s + self.front_m, self._front
        self._front = max(front, before)
        if not len(self.stop_s) or front <= before:
            return False
        crossed = (self.stop_s > before) & (self.stop_s <= front)
        ran = bool(np.any(self.lights.head_state[self.heads[crossed]] == RED)) if crossed.any() else False
        self.red_runs += ran
        return ran

    def ahead(self, s: float, horizon_m: float = 60.0) -> LightAhead | None:
        """The first stop line ahead of the ego's front within `horizon_m` (None: no light there)."""
        if not len(self.stop_s):
            return None
        d = self.stop_s - (s + self.front_m)
        k = np.flatnonzero((d > -1.0) & (d <= horizon_m))
        if not len(k):
            return None
        j = int(k[0])
        head = int(self.heads[j])
        xy = self.lights.plan.head_xy[head]
        return LightAhead(head, int(self.lights.head_state[head]), float(d[j]), (float(xy[0]), float(xy[1])))

    def state_ahead(self, s: float, horizon_m: float = 60.0) -> tuple[int, float]:
        """(state, distance) of the next light ahead; (GREEN, inf) when none is within `horizon_m`."""
        light = self.ahead(s, horizon_m)
        return (GREEN, math.inf) if light is None else (light.state, light.distance_m)
