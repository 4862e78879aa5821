"""COVLM-RL's per-step floor and two facts about the imported towns, one core, CPU time:

    MUJOCO_GL=egl LP_NUM_THREADS=0 python benchmarks/covlm_floor.py [--town town02]

- env build: the first and a second `DrivingEnv` of the town in one process (scenes are cached);
- env step: physics + traffic, no camera, the policy's part excluded;
- six guidance views at 128 x 64 and 256 x 128 (the `seg` reasoner's input every N = 10 steps);
- sidewalks on lanes: the share of walking points within half a lane's width of a driving lane's centre.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from covlm_mj.env.driving_env import DrivingEnv, EnvConfig
from covlm_mj.sim.traffic.pedestrians import sidewalks


def cpu_ms(fn, n: int) -> float:
    """Mean CPU ms of `fn` over n calls, after one warm-up call."""
    fn()
    start = time.process_time()
    for _ in range(n):
        fn()
    return (time.process_time() - start) / n * 1000


def sidewalk_share_on_lanes(env: DrivingEnv) -> float:
    """Share of the town's pedestrian walking points lying on a driving lane."""
    net = env.town.network
    pts = sidewalks(net).pts
    on = [abs(lp.d) < net.lanes[lp.lane].width / 2 for lp in map(net.project, pts)]
    return float(np.mean(on)) if on else 0.0


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--town", default="town02")
    args = p.parse_args()
    builds = []
    for _ in range(2):
        start = time.perf_counter()
        env = DrivingEnv(EnvConfig(town=args.town))
        builds.append(time.perf_counter() - start)
    env.reset(seed=0)
    print(f"{args.town}: env build {builds[0]:.2f} s, second {builds[1]:.2f} s (wall)")
    print(f"env step {cpu_ms(lambda: env.step(np.array([0.3, 0.0])), 100):.2f} ms CPU")
    for w, h in ((128, 64), (256, 128)):
        print(f"six views {w} x {h}: {cpu_ms(lambda w=w, h=h: env.views(w, h), 20):.1f} ms CPU")
    print(f"sidewalk points on a driving lane: {sidewalk_share_on_lanes(env):.2%}")


if __name__ == "__main__":
    main()
