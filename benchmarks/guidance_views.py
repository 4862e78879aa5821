"""Guidance-view size: render ms per six-view panorama and `seg` ms per query at each view size, in one
process, sizes alternating at every pose.

    MUJOCO_GL=egl LP_NUM_THREADS=0 taskset -c 1 python benchmarks/guidance_views.py \
        [--town carla_town02] [--density regular] [--sizes 256 192 128] [--moments 120] [--repeats 3] \
        [--frames 3] [--seed 1000] [--out results/guidance_views/timing.json]

Poses: guidance moments (every 10 control steps) of episodes driven by the expert driver in the town with
regular traffic, from fresh seeds (1000 onward by default: no evaluation route, no dataset seed). At each
moment, for `repeats` rounds, every size renders `frames` panoramas with `DrivingEnv.views(w, h)` (scene
update + six draws + one readback + class mapping), the order of the sizes rotating from round to round
and from moment to moment so that no size always runs first or last. Then every size's views are reasoned
over by its own `SegBackend` (one stream each, so each tracker sees its moments in time order, as in
training): `query_ms` is one `backend.query([q])` per moment (detection, tracking, assessment, the three
answers, parse); `detect_ms` is the connected-component + ground-projection step alone, `repeats` times.
Wall ms (perf_counter) and CPU ms (process_time: with LP_NUM_THREADS=0 llvmpipe draws on the calling
thread, so CPU time is the one-core cost) are both reported. Prints one JSON document (and writes --out).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np

from covlm_mj.bench.suite import write_json
from covlm_mj.bench.timing import gl_renderer_string, machine_info
from covlm_mj.env.drivers.registry import bind, make_driver
from covlm_mj.env.driving_env import DrivingEnv
from covlm_mj.sim.traffic.config import TrafficConfig
from covlm_mj.vlm.backends.base import Query
from covlm_mj.vlm.backends.seg import SegBackend, detect


def summary(ms: list[float]) -> dict:
    """Median, mean, 10th / 90th percentile of a list of milliseconds."""
    a = np.asarray(ms, float)
    return {
        "n": len(ms),
        "median": round(float(np.median(a)), 3),
        "mean": round(float(a.mean()), 3),
        "p10_p90": [round(float(np.percentile(a, 10)), 3), round(float(np.percentile(a, 90)), 3)],
    }


def timed(fn) -> tuple[float, float, object]:
    """(wall ms, CPU ms, result) of one call."""
    t0, c0 = time.perf_counter(), time.process_time()
    out = fn()
    return 1e3 * (time.perf_counter() - t0), 1e3 * (time.process_time() - c0), out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--town", default="carla_town02")
    parser.add_argument("--density", default="regular")
    parser.add_argument("--sizes", type=int, nargs="+", default=[256, 192, 128], help="view widths (h = w/2)")
    parser.add_argument("--moments", type=int, default=120, help="guidance moments (poses) timed")
    parser.add_argument("--every", type=int, default=10, help="a moment every N control steps")
    parser.add_argument("--repeats", type=int, default=3, help="rounds of renders per moment")
    parser.add_argument("--frames", type=int, default=3, help="panoramas per size per round")
    parser.add_argument("--seed", type=int, default=1000, help="first episode seed")
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    sizes = [(w, w // 2) for w in args.sizes]

    env = DrivingEnv(town=args.town, traffic=TrafficConfig(density=args.density))
    driver = make_driver("expert")
    backends = {s: SegBackend() for s in sizes}
    render_wall = {s: [] for s in sizes}
    render_cpu = {s: [] for s in sizes}
    query_wall = {s: [] for s in sizes}
    query_cpu = {s: [] for s in sizes}
    detect_wall = {s: [] for s in sizes}
    objects = {s: [] for s in sizes}
    same_meta = {s: [] for s in sizes}

    episode, step, moment = 0, 0, 0
    obs, _ = env.reset(seed=args.seed)
    bind(driver, env)
    for s in sizes:  # renderers, GL contexts and rigs are made here, untimed
        env.views(*s)
        detect(env.views(*s), backends[s]._rig(None, env.views(*s)))
    gl = gl_renderer_string()
    while moment < args.moments:
        if step % args.every == 0:
            for r in range(args.repeats):
                shift = (moment + r) % len(sizes)
                for s in sizes[shift:] + sizes[:shift]:
                    for _ in range(args.frames):
                        wall, cpu, _ = timed(lambda s=s: env.views(*s))
                        render_wall[s].append(wall)
                        render_cpu[s].append(cpu)
            shift = moment % len(sizes)
            metas = {}
            for s in sizes[shift:] + sizes[:shift]:
                x = env.vlm_inputs(*s)
                q = Query.from_inputs(x, stream=0)
                rig = backends[s]._rig(q.rig, q.views)
                for _ in range(args.repeats):
                    wall, _, dets = timed(lambda q=q, rig=rig: detect(q.views, rig))
                    detect_wall[s].append(wall)
                objects[s].append(len(dets))
                wall, cpu, dialogues = timed(lambda s=s, q=q: backends[s].query([q]))
                query_wall[s].append(wall)
                query_cpu[s].append(cpu)
                metas[s] = dialogues[0].meta_action.name
            for s in sizes:
                same_meta[s].append(metas[s] == metas[sizes[0]])
            moment += 1
        obs, _, terminated, truncated, _ = env.step(driver.act(obs))
        step += 1
        if terminated or truncated:
            episode += 1
            obs, _ = env.reset(seed=args.seed + episode)
            bind(driver, env)
            step = 0
            for b in backends.values():  # a new episode: a new stream's trackers
                b._tracks.clear()
    env.close()

    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                                check=True, cwd=Path(__file__).parent).stdout.strip()  # fmt: skip
    except (OSError, subprocess.CalledProcessError):
        commit = "unknown"
    result = {
        "benchmark": "guidance_views", "commit": commit, "machine": machine_info(), "gl_renderer": gl,
        "affinity": sorted(os.sched_getaffinity(0)), "town": args.town, "density": args.density,
        "moments": args.moments, "episodes": episode + 1, "seeds": [args.seed, args.seed + episode],
        "repeats": args.repeats, "frames": args.frames, "sizes": {},
    }  # fmt: skip
    base = sizes[0]
    for s in sizes:
        rw = statistics.median(render_wall[s])
        result["sizes"][f"{s[0]}x{s[1]}"] = {
            "render_ms_per_panorama": summary(render_wall[s]),
            "render_cpu_ms_per_panorama": round(float(np.mean(render_cpu[s])), 3),
            "seg_query_ms": summary(query_wall[s]),
            "seg_query_cpu_ms": round(float(np.mean(query_cpu[s])), 3),
            "seg_detect_ms": summary(detect_wall[s]),
            "render_plus_query_ms": round(rw + statistics.median(query_wall[s]), 3),
            "render_speedup_vs_first": round(statistics.median(render_wall[base]) / rw, 3),
            "objects_per_query_mean": round(float(np.mean(objects[s])), 2),
            "meta_action_same_as_first_size": round(float(np.mean(same_meta[s])), 4),
        }
    print(json.dumps(result, indent=1))
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        write_json(result, args.out)


if __name__ == "__main__":
    main()
