"""Camera-free env throughput on one core: env steps/s, raw mj_step substeps/s, and the overhead ratio.

    python benchmarks/env_steps.py [--steps 3000] [--repeats 5] [--towns town02 town03]

The ratio is env step time / (substeps x mj_step time): how close the Python around MuJoCo is to the
physics floor. The policy is the scripted pure-pursuit driver, so episodes look like real driving.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time

import mujoco
import numpy as np

from covlm_mj.agents.pure_pursuit import PurePursuitAgent
from covlm_mj.env.driving_env import DrivingEnv


def env_rate(env: DrivingEnv, steps: int, seed: int) -> float:
    """Env steps/s over `steps` steps of the pure-pursuit driver (actions precomputed per step)."""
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


def physics_rate(env: DrivingEnv, substeps: int) -> float:
    """Raw mj_step substeps/s of the env's model, driving straight at moderate throttle."""
    world = env.world
    env.reset(seed=0)
    world.car.apply_control(world.data, 0.3, 0.0)
    t0 = time.perf_counter()
    mujoco.mj_step(world.model, world.data, nstep=substeps)
    return substeps / (time.perf_counter() - t0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--towns", nargs="+", default=["town02", "town03"])
    args = parser.parse_args()
    print(
        f"# {platform.processor() or platform.machine()}, {os.cpu_count()} cores, mujoco {mujoco.__version__}"
    )
    results = {}
    for town in args.towns:
        env = DrivingEnv(town=town)
        rates = [env_rate(env, args.steps, seed=100 * r) for r in range(args.repeats)]
        phys = [physics_rate(env, args.steps * env.world.substeps // 4) for _ in range(args.repeats)]
        step_s = 1.0 / statistics.median(rates)
        floor_s = env.world.substeps / statistics.median(phys)
        results[town] = {
            "env_steps_per_s": round(statistics.median(rates), 1),
            "env_steps_per_s_spread": [round(min(rates), 1), round(max(rates), 1)],
            "mj_substeps_per_s": round(statistics.median(phys), 1),
            "substeps_per_step": env.world.substeps,
            "overhead_ratio": round(step_s / floor_s, 3),
            "ngeom": int(env.world.model.ngeom),
        }
        print(f"{town}: {json.dumps(results[town])}")


if __name__ == "__main__":
    np.set_printoptions(precision=3)
    main()
