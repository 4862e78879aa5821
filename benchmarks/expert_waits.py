"""The expert on a town's eval routes: outcomes and the longest standstill per episode (the evidence
behind the protocol's 45 s stuck limit, results/README.md section 4.2).

    MUJOCO_GL=egl python benchmarks/expert_waits.py TOWN DENSITY N [FIRST_ROUTE] [STUCK_S] [ROUTES_VERSION]
"""

from __future__ import annotations

import sys
import time
from collections import Counter

import numpy as np

from covlm_mj.env.drivers.expert import ExpertDriver
from covlm_mj.env.driving_env import DrivingEnv
from covlm_mj.evaluation.routes import load_eval_routes, routes_path
from covlm_mj.sim.traffic.config import TrafficConfig
from covlm_mj.towns.registry import load_town


def main(argv: list[str]) -> None:
    town, density, n = argv[0], argv[1], int(argv[2])
    first = int(argv[3]) if len(argv) > 3 else 0
    stuck_s = float(argv[4]) if len(argv) > 4 else 45.0
    version = int(argv[5]) if len(argv) > 5 else 2
    env = DrivingEnv(town=town, traffic=TrafficConfig(density=density), stuck_time_s=stuck_s)
    routes = load_eval_routes(load_town(town), routes_path(town, version))
    expert, outcomes, longest, steps, start = ExpertDriver(env), Counter(), [], 0, time.time()
    for entry in routes.routes[first : first + n]:
        obs, _ = env.reset(seed=entry.seed, options={"route": entry.route})
        still = most = 0
        while True:
            obs, _, terminated, truncated, info = env.step(expert.act(obs))
            steps += 1
            still = still + 1 if abs(env.speed_kmh) < 1.0 else 0
            most = max(most, still)
            if terminated or truncated:
                break
        outcomes[info["termination_reason"]] += 1
        longest.append(most * env.world.dt)
        if info["termination_reason"] != "success":
            print(entry.index, info["termination_reason"], info["collision_with"] or None, expert.reason)
    w = np.array(longest)
    print(
        f"max standstill s: p50 {np.median(w):.1f} p90 {np.percentile(w, 90):.1f} max {w.max():.1f}; "
        f">10s {int((w > 10).sum())} >30s {int((w > 30).sum())}"
    )
    print(town, density, dict(outcomes), f"{steps / (time.time() - start):.0f} steps/s")


if __name__ == "__main__":
    main(sys.argv[1:])
