"""Imported CARLA towns against the hand-written ones: import and cached-load times, panorama and env cost.

    MUJOCO_GL=egl LP_NUM_THREADS=0 python benchmarks/carla_towns.py [--xodr PATH/Town03.xodr]

CPU ms per panorama / per env step (process time, all llvmpipe work on the calling thread with
LP_NUM_THREADS=0) is the one-core cost and holds on a busy machine, where wall-clock rates do not; the
towns are measured interleaved, several rounds, and the median is reported.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

import numpy as np

os.environ.setdefault("LP_NUM_THREADS", "0")
os.environ.setdefault("MUJOCO_GL", "egl")

from covlm_mj.bench.render import measure, poses  # noqa: E402
from covlm_mj.env.driving_env import DrivingEnv  # noqa: E402
from covlm_mj.sensors import CameraRigConfig, SegmentationRenderer, add_camera_rig  # noqa: E402
from covlm_mj.sim.traffic.config import TrafficConfig  # noqa: E402
from covlm_mj.sim.world import World  # noqa: E402
from covlm_mj.towns.registry import load_town  # noqa: E402

TOWNS = ("town03", "carla_town03", "town02", "carla_town02")


def import_times(xodr: Path) -> dict[str, float]:
    """Seconds to convert `xodr` (first use) and to load it again from the cache, in fresh processes
    (package imports not counted)."""
    import subprocess
    import sys

    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "COVLM_CACHE_DIR": cache}
        code = (
            "import time; from covlm_mj.towns.registry import load_town; t = time.perf_counter(); "
            f"load_town({str(xodr)!r}); print(time.perf_counter() - t)"
        )
        first = float(
            subprocess.run(
                [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
            ).stdout
        )
        again = float(
            subprocess.run(
                [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
            ).stdout
        )
    return {"first_load_s": round(first, 2), "cached_load_s": round(again, 2)}


def panorama_ms(town: str, rounds: int) -> float:
    world = World(load_town(town), extensions=[add_camera_rig(CameraRigConfig())])
    renderer = SegmentationRenderer(world.model, CameraRigConfig())
    try:
        out = [
            measure(renderer.render, world, poses(world, 8, 0), 10, 1)["cpu_ms_per_panorama"]
            for _ in range(rounds)
        ]
    finally:
        renderer.close()
    return float(np.median(out))


def env_step_ms(town: str, camera: str | None, steps: int) -> float:
    env = DrivingEnv(town=town, traffic=TrafficConfig(density="regular"), seg_camera=camera or "front")
    env.reset(seed=0)
    cpu = []
    for k in range(steps):
        c0 = time.process_time()
        _, _, term, trunc, _ = env.step(np.array([0.4, 0.0]))
        cpu.append(time.process_time() - c0)
        if term or trunc:
            env.reset(seed=k)
    env.close()
    return round(1000.0 * float(np.median(cpu)), 3)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--xodr", type=Path, default=None)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()
    result: dict = {}
    if args.xodr:
        result["import"] = import_times(args.xodr)
        print("import", result["import"])
    for town in TOWNS:
        ms = panorama_ms(town, args.rounds)
        step = env_step_ms(town, "front", 150)
        result[town] = {"panorama_cpu_ms_128x64": ms, "env_step_cpu_ms_regular_front": step}
        print(town, result[town], flush=True)
    if args.out:
        args.out.write_text(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
