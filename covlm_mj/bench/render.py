"""Six-view panorama rendering rate of the batched SegmentationRenderer, physics not timed.

Per panorama: scene update + six draws + one readback + class mapping, on poses spread along a seeded
random route. CPU ms per panorama is reported too: with LP_NUM_THREADS=0 all llvmpipe work is on the
calling thread, so it is the one-core cost even on a busy machine.
"""

from __future__ import annotations

import time

import numpy as np

from covlm_mj.bench.timing import Figure, gl_renderer_string
from covlm_mj.sensors import CameraRigConfig, SegmentationRenderer, add_camera_rig
from covlm_mj.sim.world import World
from covlm_mj.towns.registry import load_town

GL_RENDERER: dict[str, str] = {}  # the GL renderer string, read while a benchmark context is current

#: view sizes (width, height): the env's default, the `seg` reasoner's, InternVL's (H = 448)
PANORAMA_SIZES = {"env": (128, 64), "seg_vlm": (256, 128), "internvl": (896, 448)}


def poses(world: World, n: int, seed: int) -> list[tuple[float, float, float]]:
    """`n` (x, y, yaw) lane poses spread along a seeded random route."""
    route = world.town.planner.random_route(np.random.default_rng(seed))
    idx = np.linspace(0, len(route.waypoints) - 1, n).astype(int)
    return [(*map(float, route.waypoints[i]), float(route.headings[i])) for i in idx]


def measure(render, world: World, pose_list, frames: int, repeats: int) -> dict:
    """Median / spread of panoramas/s and CPU ms per panorama over `repeats` passes through the poses."""
    rates, cpu = [], []
    for _ in range(repeats):
        wall = proc = 0.0
        for x, y, yaw in pose_list:
            world.reset(x, y, yaw)
            render(world.data)  # warm this pose
            t0, c0 = time.perf_counter(), time.process_time()
            for _ in range(frames):
                render(world.data)
            wall += time.perf_counter() - t0
            proc += time.process_time() - c0
        n = frames * len(pose_list)
        rates.append(n / wall)
        cpu.append(1000.0 * proc / n)
    return {
        "panoramas_per_s": Figure.of(rates).to_dict(),
        "cpu_ms_per_panorama": round(Figure.of(cpu).median, 3),
    }


def panorama_rates(town: str, frames: int, repeats: int, n_poses: int = 8, seed: int = 0) -> dict:
    """Panoramas/s of one town at every size of PANORAMA_SIZES (fewer frames at the large sizes)."""
    world = World(load_town(town), extensions=[add_camera_rig(CameraRigConfig())])
    pose_list = poses(world, n_poses, seed)
    out = {"ngeom": int(world.model.ngeom)}
    for name, (width, height) in PANORAMA_SIZES.items():
        scale = max(width // 128, 1) ** 2
        renderer = SegmentationRenderer(world.model, CameraRigConfig(width=width, height=height))
        GL_RENDERER.setdefault("name", gl_renderer_string())
        try:
            result = measure(renderer.render, world, pose_list, max(frames // scale, 2), repeats)
        finally:
            renderer.close()
        out[name] = {"view": f"{width}x{height}", **result}
    return out
