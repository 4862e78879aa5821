"""Episode videos: six segmentation views in the rig layout, a bird's-eye map, speed / action bars and
the VLM's dialogue and meta-action, written as MP4 with OpenCV (the frame is drawn by
`covlm_mj.env.render`, the same picture as `DrivingEnv.render()`)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import cv2
from rich.progress import Progress
from stable_baselines3.common.vec_env import VecEnv

from covlm_mj.env.drivers.rollout import Policy
from covlm_mj.env.driving_env import DrivingEnv
from covlm_mj.env.render import FrameComposer
from covlm_mj.env.vec_env import base_env
from covlm_mj.vlm.guidance import find_guidance


class EpisodeVideo:
    """Writes one composite frame (`covlm_mj.env.render.FrameComposer`) per step of a DrivingEnv to an MP4."""

    def __init__(
        self, env: DrivingEnv, out: Path, fps: float = 10.0, view_width: int = 256, map_m: float = 60.0
    ):
        self.env, self.out = env, Path(out)
        self.composer = FrameComposer(env, view_width, map_m)
        self.width, self.height = self.composer.width, self.composer.height
        self.out.parent.mkdir(parents=True, exist_ok=True)
        self.writer = cv2.VideoWriter(
            str(self.out), cv2.VideoWriter_fourcc(*"mp4v"), fps, (self.width, self.height)
        )
        if not self.writer.isOpened():
            raise RuntimeError(f"cannot open {self.out} for writing an MP4 video")
        self.frames = 0

    def add_frame(self, info: dict[str, Any], dialogue: Any = None) -> None:
        """Append the frame of the env's current state; `dialogue` is the VLM decision in force, if any."""
        self.writer.write(self.composer.compose(info, dialogue))
        self.frames += 1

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
