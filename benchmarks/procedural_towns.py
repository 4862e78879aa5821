"""Procedural towns against town03: CPU seconds to build a town (generate or read + lane network + MJCF
scene + compile) and CPU ms per six-view 128x64 segmentation panorama.

    MUJOCO_GL=egl LP_NUM_THREADS=0 python benchmarks/procedural_towns.py [--towns 10] [--out FILE.json]

CPU time (process time; llvmpipe works on the calling thread with LP_NUM_THREADS=0) is the one-core cost
and holds on a busy machine. Each figure is the median of `--rounds` runs.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

os.environ.setdefault("LP_NUM_THREADS", "0")
os.environ.setdefault("MUJOCO_GL", "egl")

from covlm_mj.bench.render import measure, poses  # noqa: E402
from covlm_mj.sensors import CameraRigConfig, SegmentationRenderer, add_camera_rig  # noqa: E402
from covlm_mj.sim.world import World  # noqa: E402
from covlm_mj.towns.network import RoadNetwork  # noqa: E402
from covlm_mj.towns.procedural import STYLES, generate_town_data, parse_name, town_name  # noqa: E402
from covlm_mj.towns.registry import Town, resolve_town  # noqa: E402
from covlm_mj.towns.routing import RoutePlanner  # noqa: E402
from covlm_mj.towns.schema import load_town_spec  # noqa: E402


def build(name: str) -> tuple[Town, World, dict[str, float]]:
    """The town built from scratch (no caches), its world with the camera rig, and CPU seconds per part."""
    c0 = time.process_time()
    parsed = parse_name(name)
    if parsed is not None:
        style, seed, size = parsed
        spec = generate_town_data(seed, size, style).spec
    else:
        spec = load_town_spec(resolve_town(name))
    c1 = time.process_time()
    network = RoadNetwork(spec)
    town = Town(spec.name, Path(name), spec, network, RoutePlanner(network))
    c2 = time.process_time()
    world = World(town, extensions=[add_camera_rig(CameraRigConfig())])
    c3 = time.process_time()
    parts = {"spec_s": c1 - c0, "network_s": c2 - c1, "world_s": c3 - c2, "build_s": c3 - c0}
    return town, world, parts


def panorama_ms(world: World) -> float:
    """CPU ms per six-view 128x64 panorama at 8 poses along a seeded route."""
    renderer = SegmentationRenderer(world.model, CameraRigConfig())
    try:
        return float(measure(renderer.render, world, poses(world, 8, 0), 10, 1)["cpu_ms_per_panorama"])
    finally:
        renderer.close()


def measure_town(name: str, rounds: int) -> dict[str, float]:
    """Median build parts and panorama cost of one town over `rounds` builds."""
    runs = []
    for _ in range(rounds):
        _, world, parts = build(name)
        parts["panorama_cpu_ms"] = panorama_ms(world)
        parts["ngeom"] = float(world.model.ngeom)
        runs.append(parts)
    return {k: round(float(np.median([r[k] for r in runs])), 3) for k in runs[0]}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--towns", type=int, default=10, help="generated towns (styles in turn, seeds 0, 1, ...)")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()
    names = [town_name(STYLES[k % len(STYLES)], k) for k in range(args.towns)]
    result: dict = {"town03": measure_town("town03", args.rounds)}
    print("town03", result["town03"], flush=True)
    for name in names:
        result[name] = measure_town(name, args.rounds)
        print(name, result[name], flush=True)
    base = result["town03"]
    gen = [result[n] for n in names]
    result["summary"] = {
        f"{k}_ratio_to_town03": {
            "median": round(float(np.median([g[k] for g in gen])) / base[k], 2),
            "max": round(max(g[k] for g in gen) / base[k], 2),
        }
        for k in ("build_s", "panorama_cpu_ms")
    }
    print(json.dumps(result["summary"], indent=1))
    if args.out:
        args.out.write_text(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
