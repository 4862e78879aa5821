"""Physics floor, env steps/s per sensor mode, the overhead ratio and memory of the driving env.

The driver is the scripted pure-pursuit agent; its own time is never counted. Modes: `empty` / `regular`
= no cameras with that traffic; `front` / `all` = the segmentation camera(s) every step (regular
traffic); `covlm` = regular traffic plus VLM guidance (`seg` backend every 10 steps, 256 x 128 views).
"""

from __future__ import annotations

import multiprocessing as mp
import time
from collections.abc import Callable

import mujoco
import numpy as np
from stable_baselines3.common.vec_env import VecEnv

from covlm_mj.bench.timing import peak_rss_mb, rss_mb
from covlm_mj.env.drivers.pure_pursuit import PurePursuitAgent
from covlm_mj.env.driving_env import DrivingEnv, EnvConfig
from covlm_mj.sim.traffic.config import TrafficConfig

ENV_MODES = ("empty", "regular", "front", "all", "covlm")
CAMERA_VIEWS = {"front": (1,), "all": None}


def env_config(town: str, mode: str) -> EnvConfig:
    """The env config of a benchmark mode (see the module docstring)."""
    if mode not in ENV_MODES:
        raise ValueError(f"unknown env benchmark mode {mode!r}; allowed: {', '.join(ENV_MODES)}")
    density = "empty" if mode == "empty" else "regular"
    camera = mode if mode in CAMERA_VIEWS else None
    return EnvConfig(town=town, traffic=TrafficConfig(density=density), seg_camera=camera)


def make_env(town: str, mode: str) -> DrivingEnv:
    """The env of a benchmark mode."""
    return DrivingEnv(env_config(town, mode))


def env_rate(env: DrivingEnv, steps: int, seed: int) -> float:
    """Env steps/s of the pure-pursuit driver over `steps` steps (new seeded routes as episodes end)."""
    agent = PurePursuitAgent()
    obs, _ = env.reset(seed=seed)
    elapsed = 0.0
    for _ in range(steps):
        action = agent.act(obs)
        t0 = time.perf_counter()
        obs, _, terminated, truncated, _ = env.step(action)
        elapsed += time.perf_counter() - t0
        if terminated or truncated:
            seed += 1
            obs, _ = env.reset(seed=seed)
    return steps / elapsed


def vec_rate(make: Callable[[], VecEnv], steps: int, seed: int, guided: bool = False) -> float:
    """World-steps/s of a VecEnv of DrivingEnvs over `steps` batch steps (with VLM guidance: `seg`,
    N = 10, 256 x 128 views), the pure-pursuit driver's time excluded."""
    venv = make()
    if guided:
        from covlm_mj.vlm.config import GuidanceConfig
        from covlm_mj.vlm.guidance import GuidanceVecEnv, make_guidance

        venv = GuidanceVecEnv(venv, make_guidance(GuidanceConfig()))
    agent = PurePursuitAgent()
    venv.seed(seed)
    obs = venv.reset()
    n, elapsed = venv.num_envs, 0.0
    try:
        for _ in range(steps):
            actions = np.stack([agent.act({k: v[i] for k, v in obs.items()}) for i in range(n)])
            t0 = time.perf_counter()
            obs, *_ = venv.step(actions)
            elapsed += time.perf_counter() - t0
    finally:
        venv.close()
    return n * steps / elapsed


def guided_rate(town: str, steps: int, seed: int) -> float:
    """Steps/s of a one-env GuidanceVecEnv (seg backend, N = 10, regular traffic), agent time excluded."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    return vec_rate(lambda: DummyVecEnv([lambda: make_env(town, "regular")]), steps, seed, guided=True)


def physics_rate(env: DrivingEnv, substeps: int) -> float:
    """Raw `mj_step` substeps/s of the env's model (NPCs frozen where the reset put them)."""
    env.reset(seed=0)
    world = env.world
    world.car.apply_control(world.data, 0.3, 0.0)
    t0 = time.perf_counter()
    mujoco.mj_step(world.model, world.data, nstep=substeps)
    return substeps / (time.perf_counter() - t0)


def render_seconds(env: DrivingEnv, mode: str, frames: int) -> float:
    """Seconds per observation render of a camera mode (0 for camera-free modes)."""
    if mode not in CAMERA_VIEWS:
        return 0.0
    env.reset(seed=0)
    which = CAMERA_VIEWS[mode]
    env.views(which=which)  # context and scene warm
    t0 = time.perf_counter()
    for _ in range(frames):
        env.views(which=which)
    return (time.perf_counter() - t0) / frames


def overhead_ratio(steps_per_s: float, substeps_per_s: float, substeps: int, render_s: float) -> float:
    """Env step time / (substeps x mj_step time + render time): 1.0 = no Python around MuJoCo."""
    floor = substeps / substeps_per_s + render_s
    return (1.0 / steps_per_s) / floor


def reset_memory(town: str, resets: int) -> dict[str, float]:
    """Resident memory (MB) before and after `resets` resets of one env with regular traffic."""
    env = make_env(town, "regular")
    env.reset(seed=0)
    env.step(np.zeros(2))
    before = rss_mb()
    for s in range(resets):
        env.reset(seed=s)
    env.close()
    return {"resets": resets, "rss_before_mb": round(before, 1), "rss_after_mb": round(rss_mb(), 1)}


def _peak_of_env_process(town: str, mode: str, steps: int) -> float:
    env = make_env(town, mode)
    env_rate(env, steps, seed=0)
    env.close()
    return peak_rss_mb()


def env_process_peak_mb(town: str, mode: str = "all", steps: int = 200) -> float:
    """Peak RSS (MB) of a fresh process that builds one env of `mode` and drives it `steps` steps."""
    with mp.get_context("spawn").Pool(1) as pool:
        return round(pool.apply(_peak_of_env_process, (town, mode, steps)), 1)
