"""What a DrivingEnv's sensors and VLM step see: the six segmentation views (traffic lights' lamps in
their state), the driving context the VLM is told, and the exact state the oracle reasoner reads."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from covlm_mj.sensors.cameras import CameraRigConfig

PRIVILEGED_RANGE_M = 80.0  # static obstacles this close are in the privileged state


class EnvSensing:
    """The sensing half of `covlm_mj.env.driving_env.DrivingEnv` (a mixin: it reads the env's config,
    world, renderers, lights, tracker and road users)."""

    def camera_config(self, width: int | None = None, height: int | None = None) -> CameraRigConfig:
        """The rig config at another image size (same aspect ratio: the model's cameras fix the FOV)."""
        cam = self.cfg.camera
        width, height = width or cam.width, height or cam.height
        if width * cam.height != height * cam.width:
            raise ValueError(
                f"views of {width} x {height} do not keep the rig's aspect ratio {cam.width}:{cam.height}"
            )
        return dataclasses.replace(cam, width=width, height=height)

    def views(
        self, width: int | None = None, height: int | None = None, which: tuple[int, ...] | None = None
    ) -> np.ndarray:
        """The six class images (6, H, W) uint8 of the current state in rig order, rendered on demand
        (`which`: only these rig indices, e.g. (1,) for the front view)."""
        from covlm_mj.sensors.renderer import SegmentationRenderer

        cfg = self.camera_config(width, height)
        key = (cfg.width, cfg.height)
        if key not in self._renderers:
            backend = self.cfg.render_backend
            self._renderers[key] = SegmentationRenderer(self.world.model, cfg, backend=backend)
        lamps = (self._lamps, self.lights.lamp_classes()) if len(self._lamps) else None
        return self._renderers[key].render(self.world.data, views=which, geom_classes=lamps)

    def vlm_inputs(
        self, width: int | None = None, height: int | None = None, privileged: bool = False
    ) -> dict:
        """What the VLM step needs now: six views, driving context, sim time, camera model (+ sim state)."""
        route, index = self.tracker.route, self.tracker.index
        option, distance = route.maneuver_ahead(index)
        turn_m, turn_deg = route.turn_ahead(index)
        context = {"speed_kmh": self.speed_kmh, "next_option": option.name, "distance_m": distance}
        out = {
            "views": self.views(width, height),
            "context": {**context, "turn_m": turn_m, "turn_deg": turn_deg},
            "time_s": float(self.world.data.time),
            "rig": self.camera_config(width, height),
        }
        if privileged:
            out["privileged"] = self.privileged_state()
        return out

    def privileged_state(self) -> dict[str, Any]:
        """Exact world state near the ego (for the oracle reasoner and tests; never in the observation)."""
        x, y, yaw = self.ego_pose
        state: dict[str, Any] = {"ego": [x, y, yaw, self.speed_kmh / 3.6]}
        near = np.hypot(*(self.static_obstacles - (x, y)).T) < PRIVILEGED_RANGE_M
        state["obstacles"] = self.static_obstacles[near]
        if self.road_users is not None:
            v = self.road_users.vehicles.vehicle_states()
            state["vehicles"] = {
                "xy": v.xy, "yaw": v.heading, "speed": v.speed, "length": v.length, "width": v.width,
            }  # fmt: skip
            _, ped_xy, ped_vel, _ = self.road_users.pedestrians.states()
            state["pedestrians"] = {"xy": ped_xy, "vel": ped_vel}
        if self.scenario is not None:
            state["critical"] = [dataclasses.asdict(c) for c in self.scenario.critical_objects()]
        light = self.route_lights.ahead(self.tracker.s)
        if light is not None:
            state["light"] = {"state": light.state, "distance_m": light.distance_m, "xy": light.xy}
        return state
