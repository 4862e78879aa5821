"""Episode videos: six segmentation views in the rig layout, a bird's-eye map, speed / action bars and
the VLM's dialogue and meta-action, written as MP4 with OpenCV."""

from __future__ import annotations

import os
import textwrap
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from rich.progress import Progress
from stable_baselines3.common.vec_env import VecEnv

from covlm_mj.agents.rollout import Policy
from covlm_mj.env.driving_env import DrivingEnv
from covlm_mj.semantics import PALETTE
from covlm_mj.sensors.cameras import CAMERA_NAMES, tile_panorama
from covlm_mj.towns.mapview import COLORS, MapCanvas
from covlm_mj.vlm.guidance import find_guidance

FONT = cv2.FONT_HERSHEY_SIMPLEX
NPC_COLOR = (142, 0, 0)  # BGR of the vehicle class colour
PED_COLOR = (60, 20, 220)


def base_env(venv: VecEnv) -> DrivingEnv:
    """The single DrivingEnv at the bottom of a (wrapped) one-env DummyVecEnv."""
    inner = venv
    while hasattr(inner, "venv"):
        inner = inner.venv
    return inner.envs[0].unwrapped


def _text(
    img: np.ndarray, text: str, org: tuple[int, int], scale: float = 0.45, color=(235, 235, 235)
) -> None:
    cv2.putText(img, text, org, FONT, scale, color, 1, cv2.LINE_AA)


def _bar(
    img: np.ndarray, x: int, y: int, w: int, label: str, value: float, lo: float, hi: float, color
) -> None:
    """A horizontal bar for `value` in [lo, hi]; a centre tick when the range spans zero."""
    cv2.rectangle(img, (x, y), (x + w, y + 12), (70, 70, 70), -1)
    zero = int(x + w * (0.0 - lo) / (hi - lo)) if lo < 0 < hi else x
    end = int(x + w * (np.clip(value, lo, hi) - lo) / (hi - lo))
    cv2.rectangle(img, (min(zero, end), y), (max(zero, end), y + 12), color, -1)
    _text(img, f"{label} {value:+.2f}" if lo < 0 else f"{label} {value:.1f}", (x, y - 4))


class EpisodeVideo:
    """Draws one frame per step of a DrivingEnv and writes them to an MP4 file."""

    def __init__(
        self, env: DrivingEnv, out: Path, fps: float = 10.0, view_width: int = 256, map_m: float = 60.0
    ):
        self.env, self.out = env, Path(out)
        self.view_w, self.view_h = view_width, view_width * env.cfg.camera.height // env.cfg.camera.width
        self.canvas = MapCanvas(env.town, px_per_m=4.0)
        self.map_m = map_m
        self.width = 3 * self.view_w + 2 * self.view_h
        self.height = 2 * self.view_h + 190
        self.out.parent.mkdir(parents=True, exist_ok=True)
        self.writer = cv2.VideoWriter(
            str(self.out), cv2.VideoWriter_fourcc(*"mp4v"), fps, (self.width, self.height)
        )
        if not self.writer.isOpened():
            raise RuntimeError(f"cannot open {self.out} for writing an MP4 video")
        self.frames = 0

    def _bird_eye(self) -> np.ndarray:
        env, canvas = self.env, self.canvas
        img = canvas.base()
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
        side = 2 * self.view_h
        return canvas.crop(img, (x, y), self.map_m, yaw=yaw, out_px=side)

    def add_frame(self, info: dict[str, Any], dialogue: Any = None) -> None:
        """Append the frame of the env's current state; `dialogue` is the VLM decision in force, if any."""
        env = self.env
        views = env.views(self.view_w, self.view_h)
        pano = np.ascontiguousarray(tile_panorama(PALETTE[views])[..., ::-1])  # RGB -> BGR
        for k, name in enumerate(CAMERA_NAMES):
            _text(pano, name.replace("_", "-"), ((k % 3) * self.view_w + 4, (k // 3) * self.view_h + 14))
        frame = np.full((self.height, self.width, 3), 24, np.uint8)
        frame[: 2 * self.view_h, : 3 * self.view_w] = pano
        frame[: 2 * self.view_h, 3 * self.view_w :] = self._bird_eye()
        y0 = 2 * self.view_h + 22
        throttle, steer = env.last_action
        _bar(frame, 10, y0, 180, "speed km/h", info["speed_kmh"], 0.0, 40.0, (80, 200, 80))
        _bar(frame, 210, y0, 180, "throttle", throttle, -1.0, 1.0, (80, 160, 240))
        _bar(frame, 410, y0, 180, "steer", steer, -1.0, 1.0, (240, 160, 80))
        status = (
            f"{env.town.name}  step {env.steps}  route {100 * info['route_completion']:.0f}%  "
            f"deviation {info['center_deviation']:.2f} m  {info['termination_reason']}"
        )
        _text(frame, status, (610, y0 + 10))
        if dialogue is not None:
            self._dialogue(frame, dialogue, y0 + 26)
        self.writer.write(frame)
        self.frames += 1

    def _dialogue(self, frame: np.ndarray, dialogue: Any, y: int) -> None:
        flag = " (fallback)" if dialogue.fallback else ""
        head = f"meta-action: {dialogue.meta_action.name}{flag}   [{dialogue.backend}]"
        _text(frame, head, (10, y + 8), 0.55, (0, 220, 255))
        chars = max(int(self.width / 7.2), 40)
        lines = []
        for label, answer in zip(("Identify", "Predict", "Plan"), dialogue.answers(), strict=False):
            lines += textwrap.wrap(f"{label}: {answer.splitlines()[0] if answer else ''}", chars)[:2]
        for i, line in enumerate(lines[:6]):
            _text(frame, line, (10, y + 30 + 20 * i))

    def close(self) -> None:
        """Finish the file."""
        self.writer.release()


VIDEO_SUFFIXES = (".mp4",)


def check_video_path(out: Path | str) -> Path:
    """`out` if an MP4 can be written there; otherwise a ValueError naming the path and the problem.
    Checked before the episode runs, so a bad path costs nothing and leaves nothing behind."""
    out = Path(out)
    if out.suffix.lower() not in VIDEO_SUFFIXES:
        raise ValueError(f"--out {out}: the video must be an .mp4 file")
    if out.is_dir():
        raise ValueError(f"--out {out}: is a directory; give a file name ending in .mp4")
    folder = next((p for p in out.absolute().parents if p.exists()), Path("/"))
    if not folder.is_dir() or not os.access(folder, os.W_OK | os.X_OK):
        raise ValueError(f"--out {out}: cannot write in {folder}")
    return out


def record_episode(
    venv: VecEnv, policy: Policy, out: Path, seed: int, fps: float = 10.0, view_width: int = 256
) -> dict[str, Any]:
    """Run one episode of a one-env VecEnv with `policy` and write its video; returns the episode summary."""
    env = base_env(venv)
    venv.seed(seed)
    obs = venv.reset()
    video = EpisodeVideo(env, out, fps, view_width)
    guidance = find_guidance(venv)
    info = env._info("running")
    video.add_frame(info, guidance._dialogues[0] if guidance else None)
    summary: dict[str, Any] = {}
    with Progress(transient=True) as progress:
        task = progress.add_task("recording", total=env.cfg.max_episode_steps)
        while True:
            obs, _, dones, infos = venv.step(policy(obs))
            progress.advance(task)
            if dones[0]:
                summary = infos[0]["summary"]
                break
            video.add_frame(infos[0], guidance._dialogues[0] if guidance else None)
    video.close()
    summary["frames"] = video.frames
    summary["video"] = str(out)
    return summary
