"""Gymnasium rendering: `render_mode="rgb_array"` frames (the episode video's composite), the render-mode
errors and warnings, and the recorders that need it: Gymnasium's RecordVideo, SB3's VecVideoRecorder and
rl-zoo3's train + record_video (slow)."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from functools import partial
from pathlib import Path

import cv2
import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecVideoRecorder

import covlm_mj  # noqa: F401  (registers the ids)
from covlm_mj.env.driving_env import DrivingEnv
from covlm_mj.semantics import PALETTE
from covlm_mj.sensors.cameras import tile_panorama
from covlm_mj.viz.video import EpisodeVideo

ENV_ID = "covlm/town02-v0"
WIDTH = 128  # camera view width in the frame: (2 * 64 + 190) x (3 * 128 + 2 * 64)
FRAME_SHAPE = (2 * 64 + 190, 3 * 128 + 2 * 64, 3)
REPO = Path(__file__).resolve().parents[1]


def make_rgb_env(**kwargs) -> gym.Env:
    """The registered env with rgb_array rendering at the small test frame size."""
    return gym.make(ENV_ID, render_mode="rgb_array", render_width=WIDTH, **kwargs)


def frame_count(path: Path) -> int:
    """Frames OpenCV decodes from a video file (0 when it cannot open it)."""
    cap = cv2.VideoCapture(str(path))
    n = 0
    while cap.read()[0]:
        n += 1
    cap.release()
    return n


@pytest.fixture(scope="module")
def rgb_env():
    env = make_rgb_env()
    yield env
    env.close()


def frames_of(env: gym.Env, seed: int, steps: int = 4) -> list[np.ndarray]:
    """render() after reset(seed) and after each of `steps` fixed actions."""
    env.reset(seed=seed)
    frames = [env.render()]
    for k in range(steps):
        env.step(np.array([0.6, 0.2 * (-1) ** k], np.float32))
        frames.append(env.render())
    return frames


def test_render_returns_an_rgb_uint8_composite(rgb_env):
    assert DrivingEnv.metadata == {"render_modes": ["rgb_array"], "render_fps": 10}
    assert rgb_env.render_mode == "rgb_array" and rgb_env.metadata["render_fps"] == 10
    rgb_env.reset(seed=0)
    frame = rgb_env.render()
    assert isinstance(frame, np.ndarray) and frame.dtype == np.uint8 and frame.shape == FRAME_SHAPE
    assert frame.flags.c_contiguous
    # the camera panel is the palette-coloured class images in RGB order (rows clear of the view labels)
    pano = tile_panorama(PALETTE[rgb_env.unwrapped.views(WIDTH, 64)])
    for rows in (slice(20, 64), slice(84, 128)):
        np.testing.assert_array_equal(frame[rows, : 3 * WIDTH], pano[rows])
    assert pano.std() > 10


def test_same_seed_same_frames(rgb_env):
    a, b, c = frames_of(rgb_env, 7), frames_of(rgb_env, 7), frames_of(rgb_env, 8)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)
    assert not np.array_equal(a[0], c[0])


def test_env_and_episode_video_draw_the_same_frame(rgb_env, tmp_path):
    rgb_env.reset(seed=2)
    _, _, _, _, info = rgb_env.step(np.array([0.5, 0.0]))
    video = EpisodeVideo(rgb_env.unwrapped, tmp_path / "ep.mp4", view_width=WIDTH)
    np.testing.assert_array_equal(video.composer.compose(info), rgb_env.render()[..., ::-1])
    video.close()


def test_default_frame_size_is_the_episode_videos():
    env = gym.make(ENV_ID, render_mode="rgb_array")
    env.reset(seed=0)
    assert env.render().shape == (2 * 128 + 190, 3 * 256 + 2 * 128, 3)
    env.close()


def test_unknown_render_mode_names_it_and_the_allowed_ones():
    for mode in ("human", "depth"):
        with pytest.raises(ValueError, match=rf"render_mode '{mode}'.*None, 'rgb_array'"):
            DrivingEnv(render_mode=mode)
    with pytest.raises(ValueError, match="render_mode 'depth'"), pytest.warns(UserWarning, match="depth"):
        gym.make(ENV_ID, render_mode="depth")  # Gymnasium warns, then the env refuses


def test_bad_render_width_is_refused_before_the_world_is_built():
    with pytest.raises(ValueError, match="render_width must be >= 32"):
        DrivingEnv(render_mode="rgb_array", render_width=8)
    with pytest.raises(ValueError, match="aspect ratio"):
        DrivingEnv(render_mode="rgb_array", render_width=129)


def test_render_without_a_mode_warns_and_returns_none():
    env = DrivingEnv()
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="without specifying any render mode"):
        assert env.render() is None
    env.close()


def test_gl_is_created_by_the_first_render_and_freed_by_close():
    env = DrivingEnv(render_mode="rgb_array", render_width=WIDTH)
    with pytest.raises(gym.error.ResetNeeded):
        env.render()
    env.reset(seed=0)
    assert not env._renderers  # constructing the env made no GL context
    env.render()
    (renderer,) = env._renderers.values()
    env.close()
    assert not env._renderers and renderer._ctx is None and renderer._gl is None


def test_gymnasium_env_checker_renders(rgb_env):
    from gymnasium.utils.env_checker import check_env

    check_env(rgb_env.unwrapped)  # includes the render checks and a re-make per declared render mode


def test_record_video_writes_a_playable_mp4(tmp_path):
    from gymnasium.wrappers import RecordVideo

    folder = tmp_path / "videos"
    env = RecordVideo(make_rgb_env(), str(folder), episode_trigger=lambda _: True, video_length=12)
    env.reset(seed=1)
    for _ in range(15):
        env.step(env.action_space.sample())
    env.close()
    (video,) = folder.glob("*.mp4")
    assert frame_count(video) >= 12


def test_vec_video_recorder_writes_a_playable_mp4(tmp_path):
    venv = DummyVecEnv([make_rgb_env])
    venv = VecVideoRecorder(venv, str(tmp_path), record_video_trigger=lambda step: step == 0, video_length=10)
    venv.seed(0)
    venv.reset()
    for _ in range(12):
        venv.step(np.zeros((1, 2), np.float32))
    venv.close()
    (video,) = tmp_path.glob("*.mp4")
    assert frame_count(video) >= 10


@pytest.mark.slow  # ~10 s: the forkserver worker imports torch and builds its env
def test_subprocess_workers_render_in_their_own_process():
    """The env function is pickled to a worker, whose env creates its GL context there on render()."""
    # the spec travels (as in rl-zoo3), not this test module: the worker imports only the entry point
    make = partial(gym.spec(ENV_ID).make, render_mode="rgb_array", render_width=WIDTH)
    venv = SubprocVecEnv([make], start_method="forkserver")
    venv.seed(3)
    venv.reset()
    venv.step(np.zeros((1, 2), np.float32))
    (image,) = venv.get_images()
    venv.close()
    local = make_rgb_env()
    local.reset(seed=3)
    local.step(np.zeros(2, np.float32))
    np.testing.assert_array_equal(image, local.render())
    local.close()


def _run(args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    result = subprocess.run(args, cwd=cwd, env=env, capture_output=True, text=True, timeout=1200)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    return result


@pytest.mark.slow
def test_rl_zoo3_trains_and_records_a_video(tmp_path):
    """The README's rl-zoo3 commands: PPO for 2k steps with configs/rl_zoo3.yml, then a 50-step video."""
    pytest.importorskip("rl_zoo3")
    logs = tmp_path / "logs"
    start = time.perf_counter()
    train = ["-m", "rl_zoo3.train", "--algo", "ppo", "--env", ENV_ID, "--gym-packages", "covlm_mj"]
    _run([sys.executable, *train, "--conf-file", "configs/rl_zoo3.yml", "-n", "2000", "-f", str(logs)], REPO)
    run_dir = logs / "ppo" / "covlm-town02-v0_1"
    assert (run_dir / "covlm-town02-v0.zip").is_file()
    assert (run_dir / "covlm-town02-v0" / "vecnormalize.pkl").is_file()
    # rl-zoo3's record_video has no --gym-packages: import covlm_mj (registers the ids), then run it
    record = "import covlm_mj, runpy; runpy.run_module('rl_zoo3.record_video', run_name='__main__')"
    args = ["--algo", "ppo", "--env", ENV_ID, "-f", str(logs), "-n", "50", "--no-render"]
    _run([sys.executable, "-c", record, *args], REPO)
    (video,) = (run_dir / "videos").glob("*.mp4")
    assert frame_count(video) >= 50
    print(f"rl-zoo3 train 2k steps + record 50 steps: {time.perf_counter() - start:.0f} s")
