"""The composite frame of a DrivingEnv: six segmentation views in the rig layout, a bird's-eye map, speed /
action bars, a status line and (for episode videos) the VLM's dialogue.

One drawing function for both `DrivingEnv.render()` and `covlm_mj.viz.video.EpisodeVideo`, so the
Gymnasium video wrappers and `covlm render-episode` show the same picture. It lives at env level (it
reads env state; the VLM dialogue is duck-typed, never imported) so the env may use it.
"""

from __future__ import annotations

import textwrap
from collections.abc import Mapping
from typing import Any

import cv2
import numpy as np

from covlm_mj.semantics import PALETTE
from covlm_mj.sensors.cameras import CAMERA_NAMES, tile_panorama
from covlm_mj.towns.mapview import COLORS, MapCanvas

#: A DrivingEnv, typed loosely: driving_env imports this module, so it cannot import driving_env back.
DrivingEnv = Any

FONT = cv2.FONT_HERSHEY_SIMPLEX
NPC_COLOR = (142, 0, 0)  # BGR of the vehicle class colour
PED_COLOR = (60, 20, 220)
BACKGROUND = 24
PANEL_H = 190  # bars, status and dialogue below the views
STATUS_W = 400  # room the status line needs right of the bars; else it goes on the next row


def put_text(
    img: np.ndarray, text: str, org: tuple[int, int], scale: float = 0.45, color=(235, 235, 235)
) -> None:
    """Anti-aliased text in the frame's light grey."""
    cv2.putText(img, text, org, FONT, scale, color, 1, cv2.LINE_AA)


def draw_bar(
    img: np.ndarray, x: int, y: int, w: int, label: str, value: float, lo: float, hi: float, color
) -> None:
    """A horizontal bar for `value` in [lo, hi]; a centre tick when the range spans zero."""
    cv2.rectangle(img, (x, y), (x + w, y + 12), (70, 70, 70), -1)
    zero = int(x + w * (0.0 - lo) / (hi - lo)) if lo < 0 < hi else x
    end = int(x + w * (np.clip(value, lo, hi) - lo) / (hi - lo))
    cv2.rectangle(img, (min(zero, end), y), (max(zero, end), y + 12), color, -1)
    put_text(img, f"{label} {value:+.2f}" if lo < 0 else f"{label} {value:.1f}", (x, y - 4))


class FrameComposer:
    """Draws composite frames (BGR uint8, `shape`) of one DrivingEnv's current state.

    The views come from `env.views()`, whose GL renderer is created on first use in the calling process
    and freed by `env.close()`; the composer itself holds only the town's map picture.
    """

    def __init__(self, env: DrivingEnv, view_width: int = 256, map_m: float = 60.0):
        cam = env.cfg.camera
        self.env, self.map_m = env, map_m
        self.view_w, self.view_h = view_width, view_width * cam.height // cam.width
        env.camera_config(self.view_w, self.view_h)  # fail now on a size that breaks the aspect ratio
        self.canvas = MapCanvas(env.town, px_per_m=4.0)
        self.width = 3 * self.view_w + 2 * self.view_h
        self.height = 2 * self.view_h + PANEL_H

    @property
    def shape(self) -> tuple[int, int, int]:
        """(height, width, 3) of every frame."""
        return self.height, self.width, 3

    def compose(self, info: Mapping[str, Any], dialogue: Any = None) -> np.ndarray:
        """The frame of the env's current state; `info` is the step's info dict, `dialogue` the VLM
        decision in force (a `covlm_mj.vlm.dialogue.Dialogue`), if any."""
        frame = np.full(self.shape, BACKGROUND, np.uint8)
        frame[: 2 * self.view_h, : 3 * self.view_w] = self._panorama()
        frame[: 2 * self.view_h, 3 * self.view_w :] = self._bird_eye()
        y = self._bars(frame, info, 2 * self.view_h + 22)
        if dialogue is not None:
            self._dialogue(frame, dialogue, y)
        return frame

    def _panorama(self) -> np.ndarray:
        """The six class images coloured with the palette, tiled 3 x 2 and labelled (BGR)."""
        views = self.env.views(self.view_w, self.view_h)
        pano = np.ascontiguousarray(tile_panorama(PALETTE[views])[..., ::-1])  # RGB -> BGR
        for k, name in enumerate(CAMERA_NAMES):
            org = ((k % 3) * self.view_w + 4, (k // 3) * self.view_h + 14)
            put_text(pano, name.replace("_", "-"), org)
        return pano

    def _bird_eye(self) -> np.ndarray:
        """A square map window around the ego, heading up: route, road users and the ego box."""
        env, canvas = self.env, self.canvas
        img = canvas.base()
        if env.lights is not None and env.lights.enabled:
            canvas.draw_lights(img, env.lights.plan, env.lights.head_state)
        canvas.draw_route(img, env.tracker.route.waypoints)
        if env.road_users is not None:
            v = env.road_users.vehicles.vehicle_states()
            for (x, y), yaw, length, width in zip(v.xy, v.heading, v.length, v.width, strict=True):
                canvas.draw_box(img, x, y, yaw, length, width, NPC_COLOR)
            _, ped_xy, _, _ = env.road_users.pedestrians.states()
            for xy in ped_xy:
                canvas.draw_point(img, xy, PED_COLOR, radius=3)
        x, y, yaw = env.ego_pose
        canvas.draw_box(img, x, y, yaw, 4.5, 1.8, COLORS["ego"])
        return canvas.crop(img, (x, y), self.map_m, yaw=yaw, out_px=2 * self.view_h)

    def _bars(self, frame: np.ndarray, info: Mapping[str, Any], y0: int) -> int:
        """Speed, throttle and steer bars and the status line (town, step, route, deviation, reason),
        narrower in a narrow frame; returns the row where the dialogue starts."""
        env = self.env
        throttle, steer = env.last_action
        bars = (
            ("speed km/h", info["speed_kmh"], 0.0, 40.0, (80, 200, 80)),
            ("throttle", throttle, -1.0, 1.0, (80, 160, 240)),
            ("steer", steer, -1.0, 1.0, (240, 160, 80)),
        )
        spacing = min(200, (self.width - 20) // len(bars))
        for k, (label, value, lo, hi, color) in enumerate(bars):
            draw_bar(frame, 10 + k * spacing, y0, spacing - 20, label, value, lo, hi, color)
        status = (
            f"{env.town.name}  step {env.steps}  route {100 * info['route_completion']:.0f}%  "
            f"deviation {info['center_deviation']:.2f} m  {info['termination_reason']}"
        )
        x = 10 + len(bars) * spacing
        if self.width - x >= STATUS_W:
            put_text(frame, status, (x, y0 + 10))
            return y0 + 26
        put_text(frame, status, (10, y0 + 34))
        return y0 + 46

    def _dialogue(self, frame: np.ndarray, dialogue: Any, y: int) -> None:
        """The meta-action (with the backend and a fallback flag) and two lines of each CoT answer."""
        flag = " (fallback)" if dialogue.fallback else ""
        head = f"meta-action: {dialogue.meta_action.name}{flag}   [{dialogue.backend}]"
        put_text(frame, head, (10, y + 8), 0.55, (0, 220, 255))
        chars = max(int(self.width / 7.2), 40)
        lines = []
        for label, answer in zip(("Identify", "Predict", "Plan"), dialogue.answers(), strict=False):
            lines += textwrap.wrap(f"{label}: {answer.splitlines()[0] if answer else ''}", chars)[:2]
        room = (self.height - 6 - (y + 30)) // 20 + 1  # lines that fit above the bottom edge
        for i, line in enumerate(lines[: min(6, room)]):
            put_text(frame, line, (10, y + 30 + 20 * i))
