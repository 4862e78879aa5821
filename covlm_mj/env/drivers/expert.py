"""A privileged expert driver: the upper row of every table (like CARLA's autopilot or highway-env's IDM car).

It reads the exact world state (never the policy's observation alone) and drives the route with
- pure pursuit on the route's waypoints, at the target speed capped for bends;
- IDM gap keeping to whatever is on its path: vehicles, pedestrians, parked cars and static obstacles in
  a corridor around the route ahead;
- the NPCs' own junction rule: it does not enter a junction lane while an NPC is inside, or committed to,
  a conflicting lane short of the conflict point (roundabout rings have priority, as for the NPCs);
- traffic lights: it stops before the stop line on red, and on yellow when it can stop comfortably;
- prediction: NPC cars along their lane paths and pedestrians at constant velocity, a few seconds ahead;
  where one will be in the ego's corridor while the ego is there (a crossing car, a cut-in, a person
  stepping out) the expert stops short of that point.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from covlm_mj.env.drivers.pure_pursuit import PurePursuitAgent, PurePursuitConfig
from covlm_mj.env.hazards import CORRIDOR_MARGIN_M, PEDESTRIAN_MARGIN_M, in_path, leader_gaps, light_gap
from covlm_mj.env.surroundings import EGO_HALF_LENGTH, EGO_HALF_WIDTH, project_points, surroundings
from covlm_mj.semantics import SemanticClass
from covlm_mj.sim.traffic.idm import IDMParams, idm_acceleration

if TYPE_CHECKING:
    from covlm_mj.env.driving_env import DrivingEnv

MAX_ACCEL = 3.0  # m/s^2 at throttle 1 (2 x 700 N m / 0.33 m over ~1.4 t)
MAX_BRAKE = 8.0  # m/s^2 at brake 1 (tyre-limited)


@dataclass(frozen=True)
class ExpertConfig:
    """Speeds, the path corridor, prediction and the gap-keeping (IDM) parameters of the expert."""

    target_speed_kmh: float = 25.0  # the reward's target speed
    horizon_m: float = 50.0  # route length ahead searched for leaders
    corridor_margin_m: float = CORRIDOR_MARGIN_M  # added to both half widths: what counts as "on the path"
    pedestrian_margin_m: float = PEDESTRIAN_MARGIN_M  # pedestrians move sideways: a wider corridor
    predict_s: tuple[float, ...] = (0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0)
    predict_radius_m: float = 40.0  # only moving objects this close are predicted
    time_buffer_s: float = 1.0  # a predicted conflict counts this long before and after the ego's pass
    junction_look_m: float = 30.0  # the junction rule applies to junction lanes this far ahead
    stop_before_m: float = 1.5  # where the ego's front stops before a junction lane or a conflict
    nudge_look_m: float = 25.0  # static obstacles this far ahead may shift the expert sideways
    nudge_clearance_m: float = 0.25  # kept between the car's side and a cone or barrier
    max_nudge_m: float = 1.2  # the largest sideways shift within the lane (a construction zone's taper)
    idm: IDMParams = field(
        default_factory=lambda: IDMParams(
            speed_factor=(1.0, 1.0), time_headway=1.2, min_gap=3.0, max_accel=2.0, comfort_decel=2.5
        )
    )


class ExpertDriver:
    """Drives a DrivingEnv from its privileged state: `reset(env)` binds it (or pass it here), then
    `act(obs)` after every reset and step."""

    def __init__(self, env: DrivingEnv | None = None, cfg: ExpertConfig = ExpertConfig()):
        self.env, self.cfg = env, cfg
        self.pursuit = PurePursuitAgent(PurePursuitConfig(target_speed_kmh=cfg.target_speed_kmh))
        self.reason = "cruise"  # what limits the speed now: cruise, leader, junction, conflict
        self.shift_m = 0.0  # sideways offset from the route now, passing cones and barriers (left +)

    def reset(self, env: DrivingEnv) -> None:
        """Drive `env` from now on (call after its reset; the expert keeps no other episode state)."""
        self.env, self.reason = env, "cruise"

    def __call__(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        return self.act(obs)

    def act(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        """[throttle, steer] in [-1, 1]."""
        env, cfg = self.env, self.cfg
        wps = np.asarray(obs["waypoints"], dtype=float)
        if wps.ndim == 3:  # a VecEnv's batch of one
            wps = wps[0]
        v_kmh = env.speed_kmh
        v = max(v_kmh / 3.6, 0.0)
        v0 = min(cfg.target_speed_kmh, self.pursuit.bend_speed_kmh(wps)) / 3.6
        gaps, speeds, reasons = self._constraints(v)
        steer = self.pursuit.steer(_shifted(wps, self.shift_m), v_kmh)
        a = float(idm_acceleration(cfg.idm, np.array([v]), np.array([v0]), gaps[None], speeds[None])[0])
        k = int(np.argmin(gaps))
        self.reason = reasons[k] if gaps[k] < np.inf and a < 0.0 else "cruise"
        if a >= 0.0:
            throttle = a / MAX_ACCEL
        else:
            throttle = a / MAX_BRAKE
            if v < 0.3 and gaps[k] < 6.0:
                throttle = -1.0  # hold the car while waiting
        return np.clip(np.array([throttle, steer], np.float32), -1.0, 1.0)

    # --- what limits the speed -------------------------------------------------------------------
    def _constraints(self, v: float) -> tuple[np.ndarray, np.ndarray, list[str]]:
        """Bumper gaps (m) and speeds (m/s) of every leader, virtual or real, with what each one is."""
        env, cfg = self.env, self.cfg
        t = env.tracker
        route = t.route
        s_ego = t.s
        objects = surroundings(env)
        gaps, speeds, reasons = [np.inf], [0.0], ["cruise"]
        self.shift_m = 0.0
        if len(objects):
            s, lat, along, across, v_along = project_points(
                objects.xy, objects.heading, objects.half_length, objects.half_width,
                objects.velocity, route.waypoints, route.s, s_ego - 5.0, s_ego + cfg.horizon_m,
            )  # fmt: skip
            kind = objects.kind
            walker = kind == SemanticClass.PEDESTRIAN
            margin = np.where(walker, cfg.pedestrian_margin_m, cfg.corridor_margin_m)
            static = kind == SemanticClass.STATIC_OBSTACLE
            self.shift_m = self._nudge(s[static] - along[static] - s_ego, lat[static], across[static])
            lat = lat - self.shift_m * static  # the expert passes static obstacles shifted by shift_m
            margin = np.where(static, cfg.nudge_clearance_m, margin)
            leader, leader_speed, ahead = leader_gaps(s, along, v_along, in_path(lat, across, margin), s_ego)
            gaps += leader.tolist()
            speeds += leader_speed.tolist()
            reasons += ["leader"] * len(ahead)
            on_path = np.zeros(len(objects), bool)
            on_path[ahead] = True
            gap = self._predicted_conflict(objects, on_path, v, s_ego)
            if gap is not None:
                gaps.append(gap), speeds.append(0.0), reasons.append("conflict")
        gap = self._junction_rule(s_ego, v)
        if gap is not None:
            gaps.append(gap), speeds.append(0.0), reasons.append("junction")
        gap = light_gap(env.route_lights, s_ego, v, cfg.junction_look_m, cfg.stop_before_m)
        if gap is not None:
            gaps.append(gap), speeds.append(0.0), reasons.append("light")
        return np.array(gaps), np.array(speeds), reasons

    def _nudge(self, ahead: np.ndarray, lat: np.ndarray, across: np.ndarray) -> float:
        """The lateral shift (m, left +) within `max_nudge_m` that clears the static obstacles (cones,
        barriers) in the next `nudge_look_m`, or 0 when none is needed or none is enough."""
        cfg = self.cfg
        near = (ahead > -EGO_HALF_LENGTH) & (ahead < cfg.nudge_look_m)
        reach = across[near] + EGO_HALF_WIDTH + cfg.nudge_clearance_m
        lat = lat[near]
        hit = np.abs(lat) < reach
        if not hit.any():
            return 0.0
        right, left = lat < 0, lat >= 0
        lo = float(np.max(lat[right] + reach[right], initial=-np.inf))  # shift at least this (left)
        hi = float(np.min(lat[left] - reach[left], initial=np.inf))  # at most this
        for shift in (max(lo, 0.0), min(hi, 0.0)):
            if lo <= shift <= hi and abs(shift) <= cfg.max_nudge_m:
                return shift
        return 0.0

    def _can_stop(self, gap: float, v: float) -> bool:
        """Whether the ego can stop within `gap` braking at most 6 m/s^2."""
        return v * v / 12.0 <= gap + 0.5

    def _predicted_conflict(self, objects, on_path: np.ndarray, v: float, s_ego: float) -> float | None:
        """The stop gap before the nearest point of the route ahead where a moving object is predicted to
        be while the ego is there; None if there is none (or the ego could not stop before it anyway)."""
        env, cfg = self.env, self.cfg
        speed = np.hypot(objects.velocity[:, 0], objects.velocity[:, 1])
        near = np.hypot(*(objects.xy - env.ego_pose[:2]).T) < cfg.predict_radius_m
        moving = np.flatnonzero(near & (speed > 0.3) & ~on_path)
        if not len(moving):
            return None
        times = np.asarray(cfg.predict_s)
        future = self._future_positions(objects, moving, times)  # (M, T, 2)
        m, n_t = len(moving), len(times)
        flat = future.reshape(-1, 2)
        heading = np.repeat(objects.heading[moving], n_t)
        hl, hw = np.repeat(objects.half_length[moving], n_t), np.repeat(objects.half_width[moving], n_t)
        route = env.tracker.route
        s, lat, along, across, _ = project_points(
            flat, heading, hl, hw, np.zeros_like(flat), route.waypoints, route.s, s_ego, s_ego + cfg.horizon_m
        )
        kind = np.repeat(objects.kind[moving], n_t)
        margin = np.where(kind == SemanticClass.PEDESTRIAN, cfg.pedestrian_margin_m, cfg.corridor_margin_m)
        inside = in_path(lat, across, margin) & (s - along > s_ego + EGO_HALF_LENGTH)
        if not inside.any():
            return None
        t_obj = np.tile(times, m)
        # the ego's pass over [s - along, s + along]: front arrives, rear leaves (accelerating from v)
        enter = _time_to_cover(s - along - s_ego - EGO_HALF_LENGTH, v, cfg.target_speed_kmh / 3.6)
        leave = _time_to_cover(s + along - s_ego + EGO_HALF_LENGTH, v, cfg.target_speed_kmh / 3.6)
        clash = inside & (t_obj > enter - cfg.time_buffer_s) & (t_obj < leave + cfg.time_buffer_s)
        if not clash.any():
            return None
        gap = float(np.min((s - along)[clash])) - s_ego - EGO_HALF_LENGTH - cfg.stop_before_m
        return gap if self._can_stop(gap, v) else None

    def _future_positions(self, objects, idx: np.ndarray, times: np.ndarray) -> np.ndarray:
        """(len(idx), T, 2): NPC cars along their lane paths, everything else at constant velocity."""
        out = objects.xy[idx, None, :] + objects.velocity[idx, None, :] * times[None, :, None]
        users = self.env.road_users
        if users is None:
            return out
        tm = users.vehicles
        slots = np.flatnonzero(tm.active)
        n_cars = len(slots)
        cars = np.flatnonzero(idx < n_cars)  # the surroundings list the active NPC cars first
        if not len(cars):
            return out
        st, table = tm.state, tm.lane_table
        slot = slots[idx[cars]]
        ahead = st.s_m[slot, None] + st.speed_mps[slot, None] * times[None, :]  # (C, T) from lane start
        offsets = st.path_offset_m[slot]  # (C, PATH_LEN + 1)
        k = (offsets[:, None, :-1] <= ahead[:, :, None]).sum(-1) - 1
        k = np.clip(k, 0, st.path.shape[1] - 1)
        lane = np.take_along_axis(st.path[slot], k.reshape(len(slot), -1), axis=1)
        s_lane = ahead - np.take_along_axis(offsets, k, axis=1)
        xy, _ = table.locate(lane.ravel(), s_lane.ravel())
        on_lane = ~st.lane_changing[slot]  # a lane change's S-curve: keep the constant-velocity guess
        out[cars[on_lane]] = xy.reshape(len(slot), len(times), 2)[on_lane]
        return out

    def _junction_rule(self, s_ego: float, v: float) -> float | None:
        """The NPCs' rule, for the ego: the stop gap before the next junction lane with conflicts while an
        NPC is inside or committed to a conflicting lane short of its conflict point; None to go."""
        env, cfg = self.env, self.cfg
        users = env.road_users
        if users is None:
            return None
        tm = users.vehicles
        table, st = tm.lane_table, tm.state
        route = env.tracker.route
        i0 = env.tracker.index
        i1 = int(np.searchsorted(route.s, s_ego + cfg.junction_look_m))
        lanes = route.lanes[i0 : i1 + 1]
        entering = np.flatnonzero(table.has_conflict[lanes])
        if not len(entering):
            return None
        k = i0 + int(entering[0])
        lane = int(route.lanes[k])
        if k > 0 and int(route.lanes[k - 1]) == lane or route.s[k] - s_ego < EGO_HALF_LENGTH:
            return None  # already on it: go on
        m = st.n_used
        act = st.active[:m]
        in_j = table.in_junction[st.lane[:m]]
        occ = np.where(in_j, st.lane[:m], np.where(st.committed[:m], st.path[:m, 1], table.n))
        rear = np.where(in_j, st.s_m[:m], st.s_m[:m] - st.lane_length_m[:m]) - st.half_length_m[:m]
        blocked = act & (table.clear_s[occ, lane] > rear)
        if not blocked.any():
            return None
        gap = float(route.s[k]) - s_ego - EGO_HALF_LENGTH - cfg.stop_before_m
        return gap if self._can_stop(gap, v) else None


def _time_to_cover(d: np.ndarray, v: float, v_max: float, accel: float = 1.5) -> np.ndarray:
    """Seconds to drive d metres from speed v, accelerating at `accel` up to v_max (0 for d <= 0)."""
    d = np.maximum(d, 0.0)
    v = min(max(v, 0.0), v_max)
    d_acc = (v_max * v_max - v * v) / (2 * accel)
    t_acc = (v_max - v) / accel
    accelerating = (-v + np.sqrt(v * v + 2 * accel * np.minimum(d, d_acc))) / accel
    return np.where(d <= d_acc, accelerating, t_acc + (d - d_acc) / max(v_max, 1e-3))


def _shifted(wps: np.ndarray, shift: float) -> np.ndarray:
    """Ego-frame waypoints moved `shift` metres to the left of the path they trace."""
    if shift == 0.0 or len(wps) < 2:
        return wps
    d = np.gradient(wps, axis=0)
    n = np.column_stack([-d[:, 1], d[:, 0]]) / np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-9)[:, None]
    return wps + shift * n
