"""Episode videos: six segmentation views in the rig layout, a bird's-eye map, speed / action bars and
the VLM's dialogue and meta-action, written as H.264 MP4 (plays in browsers) through imageio-ffmpeg's
ffmpeg, with a JSON timeline beside it (per frame: time, speed, action, the dialogue in force; every
dialogue's answers) that `covlm report` shows on a scrubber. The frame is drawn by `covlm_mj.env.render`,
the same picture as `DrivingEnv.render()`."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import imageio_ffmpeg
import numpy as np
from rich.progress import Progress
from stable_baselines3.common.vec_env import VecEnv

from covlm_mj.atomic import atomic_write
from covlm_mj.env.drivers.rollout import Policy
from covlm_mj.env.driving_env import DrivingEnv
from covlm_mj.env.render import FrameComposer
from covlm_mj.env.vec_env import base_env
from covlm_mj.vlm.guidance import find_guidance

VIDEO_SUFFIXES = (".mp4",)
CRF = 28  # x264 quality (lower is better and bigger): segmentation frames stay crisp at 28


def timeline_path(video: Path | str) -> Path:
    """The timeline JSON written beside a video: `ep.mp4` -> `ep.timeline.json`."""
    video = Path(video)
    return video.with_name(f"{video.stem}.timeline.json")


class EpisodeVideo:
    """Writes one composite frame (`covlm_mj.env.render.FrameComposer`) per step of a DrivingEnv to an
    H.264 MP4 (yuv420p, faststart) and its timeline; both appear at their paths only on `close()`."""

    def __init__(
        self,
        env: DrivingEnv,
        out: Path,
        fps: float = 10.0,
        view_width: int = 256,
        map_m: float = 60.0,
        crf: int = CRF,
    ):
        self.env, self.out, self.fps = env, Path(out), fps
        self.composer = FrameComposer(env, view_width, map_m)
        self.width, self.height = self.composer.width, self.composer.height
        self.out.parent.mkdir(parents=True, exist_ok=True)
        self._partial = self.out.with_name(f".{self.out.stem}.partial{self.out.suffix}")
        even = (self.width + self.width % 2, self.height + self.height % 2)  # yuv420p needs even sizes
        self._writer = imageio_ffmpeg.write_frames(
            str(self._partial),
            even,
            fps=fps,
            codec="libx264",
            pix_fmt_in="bgr24",
            pix_fmt_out="yuv420p",
            macro_block_size=1,
            output_params=["-crf", str(crf), "-preset", "veryfast", "-movflags", "+faststart"],
            ffmpeg_log_level="error",
        )
        self._writer.send(None)  # start ffmpeg: a missing encoder fails here, before the episode
        self._even = even
        self.frames = 0
        self.steps: list[dict[str, Any]] = []
        self.dialogues: dict[str, dict[str, Any]] = {}

    def add_frame(self, info: dict[str, Any], dialogue: Any = None) -> None:
        """Append the frame of the env's current state; `dialogue` is the VLM decision in force, if any."""
        frame = self.composer.compose(info, dialogue)
        if frame.shape[1::-1] != self._even:
            padded = np.zeros((self._even[1], self._even[0], 3), np.uint8)
            padded[: frame.shape[0], : frame.shape[1]] = frame
            frame = padded
        self._writer.send(np.ascontiguousarray(frame))
        throttle, steer = (float(a) for a in self.env.last_action)
        record = {"t": round(self.frames / self.fps, 3), "step": self.env.steps}
        record.update(speed_kmh=round(float(info["speed_kmh"]), 2), throttle=round(throttle, 3))
        record.update(steer=round(steer, 3), dialogue=None if dialogue is None else dialogue.id)
        if dialogue is not None and dialogue.id not in self.dialogues:
            self.dialogues[dialogue.id] = {
                "id": dialogue.id,
                "t": record["t"],
                "step": self.env.steps,
                "meta_action": dialogue.meta_action.name,
                "critical_object": dialogue.critical_object,
                "fallback": dialogue.fallback,
                "answers": dialogue.answers(),
            }
        self.steps.append(record)
        self.frames += 1

    def close(self, summary: dict[str, Any] | None = None) -> Path:
        """Finish the MP4, move it into place and write the timeline (with the episode `summary`)."""
        self._writer.close()
        os.replace(self._partial, self.out)
        timeline = {
            "video": self.out.name,
            "fps": self.fps,
            "frames": self.frames,
            "town": self.env.town.name,
            "summary": _plain(summary or {}),
            "steps": self.steps,
            "dialogues": list(self.dialogues.values()),
        }
        atomic_write(timeline_path(self.out), lambda p: Path(p).write_text(json.dumps(timeline)))
        return self.out


def _plain(summary: dict[str, Any]) -> dict[str, Any]:
    """The summary's JSON-ready values (numpy scalars as Python numbers)."""
    return {k: v.item() if isinstance(v, np.generic) else v for k, v in summary.items()}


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
    info = env.step_info()
    video.add_frame(info, guidance.dialogue(0) if guidance else None)
    summary: dict[str, Any] = {}
    with Progress(transient=True) as progress:
        task = progress.add_task("recording", total=env.cfg.max_episode_steps)
        while True:
            obs, _, dones, infos = venv.step(policy(obs))
            progress.advance(task)
            if dones[0]:
                summary = infos[0]["summary"]
                break
            video.add_frame(infos[0], guidance.dialogue(0) if guidance else None)
    video.close(summary)
    summary["frames"] = video.frames
    summary["video"] = str(out)
    return summary
