"""Scenarios of the ego lane: a vehicle cutting in, a pedestrian stepping out from behind a parked car,
a broken-down vehicle."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from covlm_mj.sim.scenarios.base import (
    PARKED_PREFIX,
    VEHICLE_SIZE,
    CriticalObject,
    Scenario,
    draw,
    frame_point,
    goal_after,
    register_scenario,
)
from covlm_mj.sim.traffic.lanetable import lane_table
from covlm_mj.sim.traffic.manager import mocap_ids
from covlm_mj.sim.traffic.pedestrians import WALK
from covlm_mj.towns.registry import Town
from covlm_mj.towns.routing import Route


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
            goal = goal_after(town, rng, lane, s0, *self.route_length_m)
            if goal is not None:
                return town.planner.plan((lane, s0), goal)
        return None

    def _setup(self, rng: np.random.Generator) -> bool:
        trig, self.lead, self.gap0 = (draw(rng, r) for r in (self.trigger_m, self.lead_m, self.start_gap_m))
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
        xy, _ = frame_point(self.net, self.run.lane, min(e + self.gap0, self.trig_s + self.lead))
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
            draw(rng, r) for r in (self.distance_m, self.trigger_m, self.walk_speed_mps)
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
        xy, h = frame_point(self.net, run.lane, s_car, d_car)
        z = self.world.cfg.scene.sidewalk_z if road.sidewalk > 0 else 0.0
        self.car_xy, self.car_s = xy, s_car + run.off
        data = self.world.data
        data.mocap_pos[parked[0]] = (*xy, z)
        data.mocap_quat[parked[0]] = (np.cos(h / 2), 0.0, 0.0, np.sin(h / 2))
        s_ped = s_car + length / 2 + self.ahead_of_car_m
        self.start, _ = frame_point(self.net, run.lane, s_ped, d_car)
        self.end, _ = frame_point(self.net, run.lane, s_ped, d_end)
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
        dist = draw(rng, self.distance_m)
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
