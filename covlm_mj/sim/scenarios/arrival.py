"""A car timed to reach a junction with the ego: the shared core of the oncoming-turn and red-light-runner
scenarios."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from covlm_mj.sim.scenarios.base import Scenario, draw


@dataclass(eq=False)
class TimedArrival(Scenario):
    """When the ego is `arm_m` from the junction, a car is spawned on another approach (`approach`, a road
    lane, driving on into `through`), its desired speed set every step so that it reaches the junction when
    the ego's current speed would bring the ego there. Subclasses find the junction in `_setup` (setting
    `approach`, `through`, `entry_s`: the route s where the ego enters it, and `exit_s`) and say when the
    event is over in `_after`. Phases: 0 armed, 1 pacing, 2 in the junction, 3 over."""

    spawn_min_speed_mps: ClassVar[float] = -math.inf  # the least desired speed the car starts with
    arm_m: float = 60.0
    npc_speed_mps: tuple[float, float] = (6.0, 9.0)
    expected_speed_mps: float = 6.0  # assumed ego speed while it is slower

    def _draw(self, rng: np.random.Generator) -> None:
        """The episode's car speed (first thing `_setup` draws, whether the event can happen or not)."""
        self.v_npc, self.slot, self.phase, self.v_set = draw(rng, self.npc_speed_mps), None, 0, -1.0

    def _arm(self, approach: int, through: int, entry_s: float, exit_s: float) -> None:
        """Records the junction found by `_setup`; spawns the car at once if the ego starts within `arm_m`."""
        self.approach, self.through, self.entry_s, self.exit_s = approach, through, entry_s, exit_s
        self.app_len = self.net.lanes[approach].length
        if self.entry_s - float(self.route.s[0]) <= self.arm_m:
            self._spawn(float(self.route.s[0]), self._ego_speed())

    def _spawn(self, ego_s: float, v_ego: float) -> None:
        eta = (self.entry_s - ego_s) / max(v_ego, self.expected_speed_mps)
        s = max(self.app_len - self.v_npc * eta, 3.0)
        v = min(self.v_npc, (self.app_len - s) / max(eta, 0.1))
        self._clear({self.approach: (s - 10.0, np.inf), self.through: (-np.inf, np.inf)})
        path = (self.through, *self.net.lanes[self.through].successors[:1])
        self.slot = self._vehicle(self.approach, s, v, path)
        self.phase = 1 if self.slot is not None else 3
        if self.slot is not None:
            self.tm.set_desired_speed(self.slot, max(v, self.spawn_min_speed_mps))
            self.v_set = v

    def step(self, ego_s: float, time_s: float) -> None:
        if not self._active or self.phase == 3:
            return
        if self.phase == 0:
            if ego_s > self.entry_s - 5.0:  # too late to set it up
                self.phase = 3
            elif self.entry_s - ego_s <= self.arm_m:
                self._spawn(ego_s, self._ego_speed())
            return
        tm, i = self.tm, self.slot
        if self.phase == 1:
            rem = self.entry_s - ego_s
            if int(tm.lane[i]) != self.approach or rem <= 0.0:  # in the junction, or the ego is
                self.phase = 2
                self._entered(i)
            else:
                eta = max(rem / max(self._ego_speed(), 2.0), 0.1)
                v_max = 1.3 * float(self.t.speed_limit[self.approach])
                v = min(max((self.app_len - float(tm.s[i])) / eta, 1.0), v_max)
                if abs(v - self.v_set) > 0.25:
                    tm.set_desired_speed(i, v)
                    self.v_set = v
        if self.phase == 2 and self._after(ego_s, i):
            self.phase = 3

    def _entered(self, i: int) -> None:
        """The car (slot i) is in the junction, or the ego is: by default it drives as traffic again."""
        self.tm.set_desired_speed(i, None)

    def _after(self, ego_s: float, i: int) -> bool:
        """Whether the event is over (phase 2 -> 3): by default once the ego has left the junction."""
        return ego_s > self.exit_s
