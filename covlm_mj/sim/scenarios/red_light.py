"""A red-light runner: where the route crosses a signalised junction, a car on a crossing approach enters
the junction on its red, across the ego's path, while the ego has green."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from covlm_mj.sim.scenarios.arrival import TimedArrival
from covlm_mj.sim.scenarios.base import CriticalObject, Run, register_scenario, route_runs
from covlm_mj.sim.traffic.lanetable import lane_table
from covlm_mj.towns.registry import Town
from covlm_mj.towns.routing import NoRouteError, Route
from covlm_mj.towns.signals import SignalPlan, signal_plan


@register_scenario("red_light_runner")
@dataclass(eq=False)
class RedLightRunner(TimedArrival):
    """The ego's light is set to turn green as the ego arrives (the junction's cycle offset is chosen for
    it); when the ego is `arm_m` from the junction, a car is spawned on an approach whose connector crosses
    the ego's, with its speed set each step so that it reaches the junction when the ego's current speed
    would bring the ego there. A car whose speed a scenario sets ignores the lights: it runs its red."""

    needs_lights: ClassVar[bool] = True
    spawn_min_speed_mps: ClassVar[float] = 1.0
    min_distance_m: float = 30.0  # the junction must start at least this far along the route
    arm_m: float = 55.0
    npc_speed_mps: tuple[float, float] = (7.0, 10.0)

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
        self._draw(rng)
        lights = self.tm.lights
        found = list(self._crossings(self.world.town, lights.plan, self.runs)) if lights.enabled else []
        if not found or self.tm.pool == 0:
            return False
        k, approach, crossing = found[int(rng.integers(len(found)))]
        self.entry_s = self.runs[k].off
        self._green_on_arrival(int(lights.plan.lane_head[self.runs[k].lane]))
        self._arm(approach, crossing, self.entry_s, self.runs[k + 1].off)
        return True

    def _green_on_arrival(self, head: int) -> None:
        """Shifts the junction's cycle so that the ego's light turns green about when the ego arrives."""
        lights = self.tm.lights
        plan, c = lights.plan, int(lights.plan.head_controller[head])
        slot = plan.green_s[c] + plan.yellow_s[c] + plan.all_red_s[c]
        eta = (self.entry_s - float(self.route.s[0])) / self.expected_speed_mps
        start = plan.head_phase[head] * slot  # cycle time at which its green begins
        lights.shift(c, (start + 0.3 * plan.green_s[c] - eta) % plan.cycle_s[c])

    def _entered(self, i: int) -> None:
        """It runs the red: its speed stays set until it is through the junction."""

    def _after(self, ego_s: float, i: int) -> bool:
        if int(self.tm.lane[i]) in (self.approach, self.through):
            return False
        self.tm.set_desired_speed(i, None)
        return True

    def critical_objects(self) -> list[CriticalObject]:
        if not self._active or self.phase not in (1, 2):
            return []
        return [self._vehicle_object("red_light_runner", self.slot)]
