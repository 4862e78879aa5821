"""The driving environment: follow a random route through a town at the target speed without failing.

Action: Box(-1, 1, (2,)) = [throttle (negative = brake), steer (+1 = left)]; out-of-range values are
clipped, NaN or infinite values raise ValueError. Observation: a Dict of the terms in
`covlm_mj.env.observations`. Reward: the paper's (see `covlm_mj.env.reward`). An episode ends on
collision, leaving the route, a heading error past the limit, getting stuck, or success (within
`success_radius_m` of the last waypoint); it is truncated after `max_episode_steps`. Rendering:
`render_mode="rgb_array"` makes `render()` return the episode video's composite frame (`covlm_mj.env.render`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from covlm_mj.env.hazards import hazard_speed_kmh
from covlm_mj.env.metrics import EpisodeRecorder
from covlm_mj.env.observations import (
    ManeuverPrior,
    ObservationTerm,
    SegCamera,
    SegGrid,
    VehicleMeasures,
    Waypoints,
)
from covlm_mj.env.render import FrameComposer
from covlm_mj.env.reward import LaneReward, RewardConfig
from covlm_mj.env.route_lights import RouteLights
from covlm_mj.env.sensing import PRIVILEGED_RANGE_M, EnvSensing  # noqa: F401  (PRIVILEGED_RANGE_M: re-export)
from covlm_mj.env.surroundings import collision_record, stuck_cause
from covlm_mj.env.town_worlds import TownWorld, TownWorldCache, static_obstacles
from covlm_mj.env.tracking import RouteTracker
from covlm_mj.semantics import BASE_CLASSES, NUM_CLASSES
from covlm_mj.sensors.cameras import CameraRigConfig, add_camera_rig
from covlm_mj.sim.road_users import RoadUsers, road_users_extension
from covlm_mj.sim.scenarios import EXTRA_SLOTS, Scenario, make_scenario, scenario_extension
from covlm_mj.sim.traffic.config import TrafficConfig
from covlm_mj.sim.traffic.lights import lamp_geoms, traffic_lights_extension
from covlm_mj.sim.world import World, WorldConfig
from covlm_mj.towns.registry import Town, load_town, town_family
from covlm_mj.towns.routing import Route
from covlm_mj.towns.signals import GREEN, signal_plan

TERMINATIONS = ("collision", "off_route", "heading", "stuck", "red_light", "success")
SEG_CAMERA_MODES = ("front", "all")
DEADLOCK_CHECK_STEPS = 10  # NPC deadlocks are sampled this often (s at 10 Hz: 1)
LIGHT_QUEUE_M = 40.0  # standing this close before a red light is waiting for it (a queue), not being stuck


@dataclass(frozen=True)
class EnvConfig:
    """Town, routes, episode limits, observation switches, reward and world settings."""

    town: str = "seen"
    route_length_m: tuple[float, float] = (150.0, 400.0)
    max_episode_steps: int = 3000
    success_radius_m: float = 5.0
    stuck_speed_kmh: float = 1.0
    stuck_time_s: float = 45.0  # the evaluation protocol's (covlm_mj.evaluation.protocol)
    action_smoothing: float = 0.0  # applied control = k * previous + (1 - k) * action (VLM-RL: 0.75)
    initial_speed_kmh: float = 0.0
    n_waypoints: int = 15
    maneuver_prior: bool = False
    seg_camera: str | None = None  # "front": (1, H, W) class ids of the front view; "all": (6, H, W)
    seg_cell: int = 1  # > 1: class counts per seg_cell x seg_cell pixels ("seg_grid") instead of ids
    camera: CameraRigConfig = field(default_factory=CameraRigConfig)
    render_backend: str | None = None  # "egl" / "osmesa"; None: $MUJOCO_GL, else egl
    traffic: TrafficConfig = field(default_factory=TrafficConfig)
    scenario: str | None = None  # a critical-object scenario: registered name, preset, or YAML file
    terminate_on_red_light: bool = False  # end the episode (a failure) when the ego runs a red light
    seg_light_states: bool = False  # the policy's camera sees lamp states (else a lamp is POLE, as CARLA)
    reward: RewardConfig = field(default_factory=RewardConfig)
    world: WorldConfig = field(default_factory=WorldConfig)

    def __post_init__(self) -> None:
        lo, hi = self.route_length_m
        if not 0 < lo <= hi:
            raise ValueError(
                f"route_length_m must be (min, max) with 0 < min <= max, got {self.route_length_m}"
            )
        for name in ("max_episode_steps", "n_waypoints"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        if self.success_radius_m <= 0 or self.stuck_time_s <= 0:
            raise ValueError("success_radius_m and stuck_time_s must be > 0")
        if not 0.0 <= self.action_smoothing < 1.0:
            raise ValueError(f"action_smoothing must be in [0, 1), got {self.action_smoothing}")
        if self.seg_camera not in (None, *SEG_CAMERA_MODES):
            raise ValueError(f"seg_camera must be None, 'front' or 'all', got {self.seg_camera!r}")
        if not 1 <= self.seg_cell <= 16:
            raise ValueError(f"seg_cell must be in 1..16 (1 = per-pixel class ids), got {self.seg_cell}")


class DrivingEnv(EnvSensing, gym.Env):
    """Route following in a MuJoCo town with a wheeled ego car (Gymnasium API)."""

    @staticmethod
    def check_config(cfg: EnvConfig) -> tuple[Scenario | None, Town]:
        """The scenario and town of `cfg`, or the one-line error an unknown one gives, without building a
        world: vector envs call it before starting subprocesses, where the error would be lost."""
        scenario = make_scenario(cfg.scenario, route_length_m=cfg.route_length_m) if cfg.scenario else None
        if scenario is not None and scenario.needs_lights and cfg.traffic.lights == "off":
            raise ValueError(
                f"scenario {cfg.scenario!r} needs traffic lights, but env.traffic.lights is 'off': set it to "
                "auto, town or rule"
            )
        return scenario, load_town(cfg.town)

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        config: EnvConfig | None = None,
        *,
        render_mode: str | None = None,
        render_width: int = 256,
        **overrides: Any,
    ):
        """`render_mode`: None or "rgb_array" (Gymnasium's; gym.make passes it); `render_width`: width of
        each camera view in the rendered frame (frame = (2h + 190) x (3w + 2h), h = w / 2 for the default
        rig). Other keywords override `config`'s fields."""
        if render_mode not in (None, *self.metadata["render_modes"]):
            allowed = ", ".join(repr(m) for m in (None, *self.metadata["render_modes"]))
            raise ValueError(f"render_mode {render_mode!r} is not supported; use one of {allowed}")
        self.render_mode, self.render_width = render_mode, render_width
        self._composer: FrameComposer | None = None  # created on the first render(): no GL before that
        cfg = config or EnvConfig()
        if overrides:
            cfg = EnvConfig(**{**cfg.__dict__, **overrides})
        self.cfg = cfg
        if render_width < 32:
            raise ValueError(f"render_width must be >= 32, got {render_width}")
        self.camera_config(render_width, render_width * cfg.camera.height // cfg.camera.width)  # aspect ok
        self.scenario, self._home_town = self.check_config(cfg)
        self.town_family = town_family(cfg.town)  # procedural:<style>[:<N>]: a town per episode
        self._worlds = TownWorldCache(self._build_town_world)
        self._use_town(self._home_town)
        self.metadata = {**self.metadata, "render_fps": cfg.world.physics.control_hz}
        self.terms: list[ObservationTerm] = [Waypoints(cfg.n_waypoints), VehicleMeasures()]
        if cfg.maneuver_prior:
            self.terms.append(ManeuverPrior())
        classes = NUM_CLASSES if cfg.seg_light_states else BASE_CLASSES
        if cfg.seg_camera is not None and cfg.seg_cell > 1:
            self.terms.append(SegGrid(cfg.camera, cfg.seg_camera, cfg.seg_cell, classes))
        elif cfg.seg_camera is not None:
            self.terms.append(SegCamera(cfg.camera, cfg.seg_camera, classes))
        self.observation_space = gym.spaces.Dict({t.key: t.space() for t in self.terms})
        self.action_space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.reward_fn = LaneReward(cfg.reward)
        self.recorder = EpisodeRecorder()
        self._stuck_steps = math.ceil(cfg.stuck_time_s / self.world.dt)
        self.tracker: RouteTracker | None = None
        self.last_action = np.zeros(2)
        self.ego_pose = (0.0, 0.0, 0.0)
        self.speed_kmh = 0.0
        self.impact_speed_kmh: float | None = None

    # --- Gymnasium API ---------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        route = (options or {}).get("route")
        self._use_town(self._episode_town((options or {}).get("town"), route))
        if route is None and self.scenario is not None:
            route = self.scenario.plan_route(self.town, self.np_random)
        if route is None:
            route = self.town.planner.random_route(self.np_random, *self.cfg.route_length_m)
        elif not isinstance(route, Route):
            raise TypeError(
                f"options['route'] must be a covlm_mj.towns.routing.Route, got {type(route).__name__}"
            )
        x, y = route.waypoints[0]
        self.world.reset(float(x), float(y), float(route.headings[0]), self.cfg.initial_speed_kmh / 3.6)
        if self.road_users is not None:
            self.road_users.reset(self.np_random, route)
        if self.scenario is not None:
            self.scenario.reset(self.np_random, route, self.road_users, self.world)
        self.tracker = RouteTracker(route)
        self.route_lights = RouteLights(route, self.town.network, self.lights, self.world.car.cfg.length / 2)
        self.route_lights.start(self.tracker.s)
        self.reward_fn.reset()
        self.recorder.reset()
        self.last_action = np.zeros(2)
        self.impact_speed_kmh = None
        self.last_reason = "running"
        self.steps = 0
        self.slow_steps = 0
        self.distance = 0.0
        self.offroad_m = 0.0
        self.ran_red_light = False
        self.npc_deadlocks = 0  # the most NPCs standing still >= 30 s (no scenario holding them) at once
        self._read_state()
        return self._observation(), self._info("running")

    def step(self, action):
        self.begin_step(action)
        self.world.advance()
        return self.end_step()

    # --- a step in two halves around the physics (a batch runs many worlds' physics at once) --------
    @staticmethod
    def check_action(action) -> np.ndarray:
        """The action as a (2,) float array, or the one-line ValueError a malformed one gets."""
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.shape != (2,):
            raise ValueError(f"action must have shape (2,) = [throttle, steer], got shape {np.shape(action)}")
        if not np.isfinite(a).all():
            raise ValueError(f"action must be finite, got {a.tolist()}")
        return a

    def begin_step(self, action, checked: bool = False) -> None:
        """The step up to the physics: smoothing, the scenario's and the road users' step, the control
        (`checked`: the action is already `check_action`'s array)."""
        a = action if checked else self.check_action(action)
        throttle, steer = min(max(a[0], -1.0), 1.0), min(max(a[1], -1.0), 1.0)
        if self.cfg.action_smoothing:
            k = self.cfg.action_smoothing
            throttle = k * self.last_action[0] + (1.0 - k) * throttle
            steer = k * self.last_action[1] + (1.0 - k) * steer
        self.last_action = np.array([throttle, steer])
        if self.scenario is not None:
            self.scenario.step(self.tracker.s, float(self.world.data.time))
        if self.road_users is not None:
            self.road_users.step()
            if self.steps % DEADLOCK_CHECK_STEPS == 0:  # a 30 s standstill needs no per-step check
                self.npc_deadlocks = max(self.npc_deadlocks, self.road_users.vehicles.deadlocked())
        self.world.apply_control(throttle, steer)

    def end_step(self):
        """The step after the physics: state, tracking, termination, reward, info and observation (the
        5-tuple of `step`)."""
        x0, y0, _ = self.ego_pose
        speed_before = self.speed_kmh
        self._read_state()
        if self.collision is not None:  # the contact itself changes the speed: keep the one before it
            self.impact_speed_kmh = abs(speed_before)
        x, y, _ = self.ego_pose
        step_distance = math.hypot(x - x0, y - y0)
        self.distance += step_distance
        self.ran_red_light = self.route_lights.update(self.tracker.s)
        if step_distance and self._off_road():
            self.offroad_m += step_distance
        self.steps += 1
        reason = self._termination()
        terminated = reason != "running"
        truncated = not terminated and self.steps >= self.cfg.max_episode_steps
        if truncated:
            reason = "timeout"
        failed = terminated and reason != "success"
        if reason == "success":
            self.tracker.mark_complete()
        t = self.tracker
        rc = self.cfg.reward
        cap = hazard_speed_kmh(self, rc.hazard_decel, rc.hazard_margin_m) if rc.hazard_speed else math.inf
        reward = self.reward_fn(self.speed_kmh, t.deviation, t.heading_error, failed, cap)
        self.recorder.record(self.speed_kmh, abs(t.deviation), reward, step_distance)
        self.last_reason = reason
        info = self._info(reason)
        if reason == "stuck":
            info["stuck_cause"] = stuck_cause(self)
        elif reason == "collision":
            info["collision"] = collision_record(self, self.contact_point)
        if terminated or truncated:
            info["npc_deadlocks"] = self.npc_deadlocks
            info["summary"] = self.recorder.summary(
                t.route.length, t.completion, reason == "success", reason, reason == "collision",
                red_lights=self.route_lights.red_runs, offroad_m=self.offroad_m,
            ).to_dict()  # fmt: skip
        return self._observation(), float(reward), terminated, truncated, info

    def render(self) -> np.ndarray | None:
        """The composite frame (H, W, 3) RGB uint8 of the current state (six segmentation views, bird's-eye
        map, bars); None, with a warning, when the env was made without a render_mode."""
        if self.render_mode is None:
            env_id = self.spec.id if self.spec is not None else "covlm/carla_town02-v0"
            gym.logger.warn(
                "You are calling render method without specifying any render mode. You can specify the "
                f'render_mode at initialization, e.g. gym.make("{env_id}", render_mode="rgb_array")'
            )
            return None
        if self.tracker is None:
            raise gym.error.ResetNeeded("Cannot call env.render() before calling env.reset()")
        if self._composer is None:
            self._composer = FrameComposer(self, self.render_width)
        frame = self._composer.compose(self._info(self.last_reason))
        return np.ascontiguousarray(frame[..., ::-1])  # BGR -> RGB

    def close(self) -> None:
        """Frees the GL renderers (views and render()) of every cached town; a later call creates them."""
        self._worlds.close()

    # --- the town of an episode ------------------------------------------------------------------
    def _build_town_world(self, town: Town) -> TownWorld:
        """A town's world (scene, ego, camera rig, road-user and scenario slots), users and obstacles."""
        cfg = self.cfg
        nv, npd = cfg.traffic.counts_in(town.network)
        pool = (nv + EXTRA_SLOTS[0], npd + EXTRA_SLOTS[1]) if self.scenario else (nv, npd)
        plan = signal_plan(town.network, cfg.traffic.lights)
        extensions = [add_camera_rig(cfg.camera), road_users_extension(cfg.traffic, pool)]
        extensions.append(traffic_lights_extension(plan))
        if self.scenario is not None:
            extensions.append(scenario_extension())
        world = World(town, cfg.world, extensions)
        has_users = nv + npd > 0 or self.scenario is not None or plan.n_heads > 0
        users = RoadUsers(world, cfg.traffic) if has_users else None
        lamps = lamp_geoms(world.model, plan.n_heads)
        return TownWorld(town, world, users, *static_obstacles(world.model), lamp_geoms=lamps)

    def share_renderers(self, pool: dict[str, dict]) -> None:
        """Draw views with the renderers in `pool`, shared with other envs of this process that hold the
        same towns (a batch's worlds; see `TownWorldCache.share_renderers`)."""
        self._worlds.share_renderers(pool)
        self._renderers = self._worlds.get(self.town).renderers

    def _use_town(self, town: Town) -> None:
        """Make `town` current: its world, road users, obstacle arrays and renderers (LRU-cached)."""
        if getattr(self, "town", None) is town:
            return
        tw = self._worlds.get(town)
        self.town, self.world, self.road_users, self._renderers = (
            tw.town,
            tw.world,
            tw.road_users,
            tw.renderers,
        )
        self.lights = tw.road_users.vehicles.lights if tw.road_users is not None else None
        self._lamps = tw.lamp_geoms
        self.static_obstacles = tw.static_obstacles
        self.static_obstacle_heading = tw.static_obstacle_heading
        self.static_obstacle_half_size = tw.static_obstacle_half_size
        self._composer = None  # its map picture is the old town's

    def _episode_town(self, town: str | Town | None, route: Route | None) -> Town:
        """options["town"] if given; else a procedural family's town drawn from the episode's generator
        (its seed-0 town when a route is given: routes are planned on a town); else the env's town."""
        if town is not None:
            return town if isinstance(town, Town) else load_town(town)
        if self.town_family is None or route is not None:
            return self._home_town
        return load_town(self.town_family.town_name(self.town_family.draw_seed(self.np_random)))

    # --- internals -------------------------------------------------------------------------------
    def _read_state(self) -> None:
        world = self.world
        self.ego_pose = world.car.pose(world.data)
        self.speed_kmh = world.car.speed(world.data) * 3.6
        self.tracker.update(*self.ego_pose)
        contact = world.ego_contact()
        self.collision, self.contact_point = contact if contact is not None else (None, None)

    def _termination(self) -> str:
        t, cfg = self.tracker, self.cfg
        if self.collision is not None:
            return "collision"
        if abs(t.deviation) > cfg.reward.max_distance_m:
            return "off_route"
        if abs(math.degrees(t.heading_error)) > cfg.reward.max_angle_center_lane_deg:
            return "heading"
        slow = abs(self.speed_kmh) < cfg.stuck_speed_kmh and not self._waiting_for_light()
        self.slow_steps = self.slow_steps + 1 if slow else 0
        if self.slow_steps >= self._stuck_steps:
            return "stuck"
        if self.ran_red_light and cfg.terminate_on_red_light:
            return "red_light"
        if t.distance_to_goal(*self.ego_pose[:2]) < cfg.success_radius_m and t.completion > 0.5:
            return "success"
        return "running"

    def _waiting_for_light(self) -> bool:
        """Whether a red or yellow light ahead holds the ego (it, or the queue it is in): not being stuck."""
        state, distance = self.route_lights.state_ahead(self.tracker.s, LIGHT_QUEUE_M)
        return state != GREEN and distance > -1.0

    def _off_road(self) -> bool:
        """Whether the car's centre is outside every driving lane (checked only once off its route's)."""
        t = self.tracker
        lane = int(t.route.lanes[min(t.index, len(t.route.lanes) - 1)])
        if abs(t.deviation) <= 0.5 * self.town.network.lanes[lane].width:
            return False
        x, y, yaw = self.ego_pose
        near = self.town.network.project(np.array([x, y]))
        return abs(near.d) > 0.5 * self.town.network.lanes[near.lane].width

    def _observation(self) -> dict[str, np.ndarray]:
        return {term.key: term(self) for term in self.terms}

    def step_info(self) -> dict[str, Any]:
        """The info dict of the current state, as `step` returns it mid-episode (e.g. after `reset`)."""
        return self._info("running")

    def _info(self, reason: str) -> dict[str, Any]:
        """The per-step info. Every key has one type at every step, reset included, so that Gymnasium's
        vector envs can merge the info of a world that just reset with the others' (`_add_info` makes a
        key's array from the first world's value): `collision_with` is "" without a collision and
        `reward_terms` the zero terms before the first step. `impact_speed_kmh` (the ego's speed just before
        its first contact) is there only once measured, a float; Gymnasium masks it (`_impact_speed_kmh`)
        for the other worlds. NaN instead would break Gymnasium's env checker (NaN != NaN)."""
        t = self.tracker
        info = {
            "speed_kmh": self.speed_kmh,
            "center_deviation": abs(t.deviation),
            "heading_error": t.heading_error,
            "distance": self.distance,
            "route_completion": t.completion,
            "route_length": t.route.length,
            "termination_reason": reason,
            "collision_with": "" if self.collision is None else self.collision.name.lower(),
            "reward_terms": self.reward_fn.terms.to_dict(),  # all zero (failed False) after reset
            "critical_objects": self.scenario.critical_objects() if self.scenario is not None else [],
            "red_lights": self.route_lights.red_runs,  # red lights the ego ran so far this episode
        }
        if self.impact_speed_kmh is not None:
            info["impact_speed_kmh"] = float(self.impact_speed_kmh)
        return info
