"""A red-light runner: where the route crosses a signalised junction, a car on a crossing approach enters
the junction on its red, across the ego's path, while the ego has green."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from covlm_mj.sim.scenarios.base import CriticalObject, Run, Scenario, draw, register_scenario, route_runs
from covlm_mj.sim.traffic.lanetable import lane_table
from covlm_mj.towns.registry import Town
from covlm_mj.towns.routing import NoRouteError, Route
from covlm_mj.towns.signals import SignalPlan, signal_plan


@register_scenario("red_light_runner")
@dataclass(eq=False)
class RedLightRunner(Scenario):
    """The ego's light is set to turn green as the ego arrives (the junction's cycle offset is chosen for
    it); when the ego is `arm_m` from the junction, a car is spawned on an approach whose connector crosses
    the ego's, with its speed set each step so that it reaches the junction when the ego's current speed
    would bring the ego there. A car whose speed a scenario sets ignores the lights: it runs its red."""

    needs_lights: ClassVar[bool] = True
    min_distance_m: float = 30.0  # the junction must start at least this far along the route
    arm_m: float = 55.0
    npc_speed_mps: tuple[float, float] = (7.0, 10.0)
    expected_speed_mps: float = 6.0  # assumed ego speed while it is slower

    def possible(self, town: Town) -> bool:
        return signal_plan(town.network, "auto").n_heads > 0

    def _crossings(self, town: Town, plan: SignalPlan, runs: list[Run]):
        """(index in runs, crossing road lane, its connector) for the signalised junctions of the route:
        a connector of the same junction that crosses the ego's and has another light."""
        table, net = lane_table(town.network), town.network
        for k, run in enumerate(runs[:-1]):
            lane = net.lanes[run.lane]
            if lane.kind != "connector" or plan.lane_head[run.lane] < 0 or run.off < self.min_distance_m:
                continue
            for other in net.lanes:
                if other.kind != "connector" or other.junction != lane.junction or not other.predecessors:
                    continue
                crosses = np.isfinite(table.clear_s[other.index, run.lane])
                if crosses and plan.lane_head[other.index] not in (-1, plan.lane_head[run.lane]):
                    yield k, other.predecessors[0], other.index

    def plan_route(self, town: Town, rng: np.random.Generator) -> Route | None:
        plan = signal_plan(town.network, "auto")  # the env's lights decide in _setup; "auto" is the default
        for _ in range(self.plan_tries):
            try:
                route = town.planner.random_route(rng, *self.route_length_m)
            except NoRouteError:
                return None
            if next(self._crossings(town, plan, route_runs(route, town.network)), None) is not None:
                return route
        return None

    def _setup(self, rng: np.random.Generator) -> bool:
        self.v_npc, self.slot, self.phase, self.v_set = draw(rng, self.npc_speed_mps), None, 0, -1.0
        lights = self.tm.lights
        found = list(self._crossings(self.world.town, lights.plan, self.runs)) if lights.enabled else []
        if not found or self.tm.pool == 0:
            return False
        k, self.approach, self.crossing = found[int(rng.integers(len(found)))]
        self.entry_s, self.exit_s = self.runs[k].off, self.runs[k + 1].off
        self.app_len = self.net.lanes[self.approach].length
        self._green_on_arrival(int(self.tm.lights.plan.lane_head[self.runs[k].lane]))
        if self.entry_s - float(self.route.s[0]) <= self.arm_m:
            self._spawn(float(self.route.s[0]), self._ego_speed())
        return True

    def _green_on_arrival(self, head: int) -> None:
        """Shifts the junction's cycle so that the ego's light turns green about when the ego arrives."""
        lights = self.tm.lights
        plan, c = lights.plan, int(lights.plan.head_controller[head])
        slot = plan.green_s[c] + plan.yellow_s[c] + plan.all_red_s[c]
        eta = (self.entry_s - float(self.route.s[0])) / self.expected_speed_mps
        start = plan.head_phase[head] * slot  # cycle time at which its green begins
        lights.offsets[c] = (start + 0.3 * plan.green_s[c] - eta) % plan.cycle_s[c]
        lights.next_change_s = -np.inf
        lights.update(lights.time_s)

    def _spawn(self, ego_s: float, v_ego: float) -> None:
        eta = (self.entry_s - ego_s) / max(v_ego, self.expected_speed_mps)
        s = max(self.app_len - self.v_npc * eta, 3.0)
        v = min(self.v_npc, (self.app_len - s) / max(eta, 0.1))
        self._clear({self.approach: (s - 10.0, np.inf), self.crossing: (-np.inf, np.inf)})
        path = (self.crossing, *self.net.lanes[self.crossing].successors[:1])
        self.slot = self._vehicle(self.approach, s, v, path)
        self.phase = 1 if self.slot is not None else 3
        if self.slot is not None:
            self.tm.set_desired_speed(self.slot, max(v, 1.0))
            self.v_set = v

    def step(self, ego_s: float, time_s: float) -> None:
        if not self._active or self.phase == 3:
            return
        if self.phase == 0:
            if ego_s > self.entry_s - 5.0:
                self.phase = 3
            elif self.entry_s - ego_s <= self.arm_m:
                self._spawn(ego_s, self._ego_speed())
            return
        tm, i = self.tm, self.slot
        if self.phase == 1:
            rem = self.entry_s - ego_s
            if int(tm.lane[i]) != self.approach or rem <= 0.0:
                self.phase = 2  # it runs the red: the speed stays set until it is through
            else:
                eta = max(rem / max(self._ego_speed(), 2.0), 0.1)
                v_max = 1.3 * float(self.t.speed_limit[self.approach])
                v = min(max((self.app_len - float(tm.s[i])) / eta, 1.0), v_max)
                if abs(v - self.v_set) > 0.25:
                    tm.set_desired_speed(i, v)
                    self.v_set = v
        if self.phase == 2 and int(tm.lane[i]) not in (self.approach, self.crossing):
            tm.set_desired_speed(i, None)
            self.phase = 3

    def critical_objects(self) -> list[CriticalObject]:
        if not self._active or self.phase not in (1, 2):
            return []
        return [self._vehicle_object("red_light_runner", self.slot)]
