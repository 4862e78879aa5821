"""Env throughput on one core: steps/s per sensor mode, the mj_step floor, overhead ratio, reset memory.

    python benchmarks/env_steps.py [--steps 2000] [--repeats 3] [--towns town02 town03]
        [--modes empty regular front all covlm] [--resets 1000]

Modes: `empty` / `regular` = no cameras with that traffic density; `front` / `all` = the segmentation
camera(s) every step (regular traffic); `covlm` = regular traffic plus VLM guidance (`seg` backend, six
256 x 128 views every 10 steps, MiniLM plan embeddings). The overhead ratio is env step time /
(substeps x mj_step time) of the same model: how close the Python around MuJoCo is to the physics floor.
The driver is the scripted pure-pursuit agent (its own time is excluded).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import statistics
import time

import mujoco
import numpy as np
import torch
from stable_baselines3.common.vec_env import DummyVecEnv

from covlm_mj.agents.pure_pursuit import PurePursuitAgent
from covlm_mj.env.driving_env import DrivingEnv
from covlm_mj.sim.traffic_config import TrafficConfig
from covlm_mj.vlm.config import GuidanceConfig
from covlm_mj.vlm.guidance import GuidanceVecEnv, make_guidance


def make_env(town: str, mode: str):
    density = "empty" if mode == "empty" else "regular"
    camera = {"front": "front", "all": "all"}.get(mode)
    return DrivingEnv(town=town, traffic=TrafficConfig(density=density), seg_camera=camera)


def env_rate(env: DrivingEnv, steps: int, seed: int) -> float:
    """Env steps/s of the pure-pursuit driver (agent time excluded)."""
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


def guided_rate(town: str, steps: int, seed: int) -> float:
    """Steps/s of a one-env GuidanceVecEnv (seg backend, N = 10), agent time excluded."""
    venv = GuidanceVecEnv(DummyVecEnv([lambda: make_env(town, "regular")]), make_guidance(GuidanceConfig()))
    agent = PurePursuitAgent()
    venv.seed(seed)
    obs = venv.reset()
    elapsed = 0.0
    for _ in range(steps):
        action = agent.act({k: v[0] for k, v in obs.items()})[None]
        t0 = time.perf_counter()
        obs, _, _, _ = venv.step(action)
        elapsed += time.perf_counter() - t0
    venv.close()
    return steps / elapsed


def physics_rate(env: DrivingEnv, substeps: int) -> float:
    """Raw mj_step substeps/s of the env's model (traffic frozen), driving straight."""
    env.reset(seed=0)
    world = env.world
    world.car.apply_control(world.data, 0.3, 0.0)
    t0 = time.perf_counter()
    mujoco.mj_step(world.model, world.data, nstep=substeps)
    return substeps / (time.perf_counter() - t0)


def reset_memory(town: str, resets: int) -> dict[str, float]:
    """Resident memory (MB) before and after `resets` resets of one env with regular traffic."""
    env = make_env(town, "regular")
    env.reset(seed=0)
    env.step(np.zeros(2))
    before = _rss_mb()
    for s in range(resets):
        env.reset(seed=s)
    return {"rss_before_mb": round(before, 1), "rss_after_mb": round(_rss_mb(), 1), "resets": resets}


def _rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--towns", nargs="+", default=["town02", "town03"])
    parser.add_argument("--modes", nargs="+", default=["empty", "regular", "front", "all", "covlm"])
    parser.add_argument("--resets", type=int, default=1000)
    args = parser.parse_args()
    torch.set_num_threads(1)
    cpu = platform.processor() or platform.machine()
    gl = os.environ.get("MUJOCO_GL", "egl")
    print(f"# {cpu}, {os.cpu_count()} cores, mujoco {mujoco.__version__}, torch {torch.__version__}, GL {gl}")
    for town in args.towns:
        for mode in args.modes:
            if mode == "covlm":
                rates = [guided_rate(town, args.steps, 100 * r) for r in range(args.repeats)]
                row = {}
            else:
                env = make_env(town, mode)
                rates = [env_rate(env, args.steps, 100 * r) for r in range(args.repeats)]
                phys = [physics_rate(env, args.steps * env.world.substeps // 4) for _ in range(args.repeats)]
                floor = env.world.substeps / statistics.median(phys)
                row = {
                    "mj_substeps_per_s": round(statistics.median(phys)),
                    "ngeom": int(env.world.model.ngeom),
                }
                row["overhead_ratio"] = round(1.0 / statistics.median(rates) / floor, 2)
                env.close()
            spread = [round(min(rates), 1), round(max(rates), 1)]
            result = {
                "town": town,
                "mode": mode,
                "steps_per_s": round(statistics.median(rates), 1),
                "spread": spread,
            }
            print(json.dumps({**result, **row}))
        if args.resets:
            print(json.dumps({"town": town, "mode": "resets", **reset_memory(town, args.resets)}))
    print(json.dumps({"peak_rss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1)}))


if __name__ == "__main__":
    main()
