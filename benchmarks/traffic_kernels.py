"""NPC vehicle step before / after the numba kernels, in one process: vehicle-step time and env steps/s.

    MUJOCO_GL=egl taskset -c 0 python benchmarks/traffic_kernels.py [--before be108f2] [--town seen]
                                                                    [--steps 3000] [--repeats 5]

"before" is covlm_mj/sim/traffic_step.py of the commit `--before` (the numpy step, loaded from git into a
module of its own and swapped into covlm_mj.sim.traffic.manager), "after" the checkout's. One camera-free env
(`covlm_mj.bench.env.make_env(town, "regular")`) is driven by the pure-pursuit agent through `env_rate`
(`--steps` steps from seed `--seed`) once per implementation and repeat, the two alternating (the order
flips every repeat), so drifts of a noisy machine hit both alike. Both replay the same episodes (the
kernels are bit-identical; the final NPC positions are compared). Per implementation: the median over
repeats of the vehicle step (`TrafficManager.step`, us per env step, with min-max) and of env steps/s.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time

import numpy as np
from traffic_golden import reference_step_module, use_step_module

import covlm_mj.sim.traffic.step as traffic_step
from covlm_mj.bench.env import env_rate, make_env


def run(env, steps: int, seed: int) -> tuple[float, float, np.ndarray]:
    """(vehicle step us per env step, env steps/s, final NPC xy) of one env_rate run."""
    veh = env.road_users.vehicles
    step, acc = type(veh).step, [0.0]

    def timed(*args, **kwargs):
        t0 = time.perf_counter()
        step(veh, *args, **kwargs)
        acc[0] += time.perf_counter() - t0

    veh.step = timed
    try:
        rate = env_rate(env, steps, seed)
    finally:
        del veh.step
    return 1e6 * acc[0] / steps, rate, env.road_users.vehicles.state.xy.copy()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", default="be108f2", help="git commit of the numpy traffic step")
    parser.add_argument("--town", default="seen")
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    affinity = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None
    print(
        f"# {platform.processor() or platform.machine()}, cpus {affinity}, town {args.town}, regular traffic"
    )
    impls = {"before": reference_step_module(args.before), "after": traffic_step}
    env = make_env(args.town, "regular")
    for mod in impls.values():  # warm-up: numba's compile or cache load, numpy's first calls
        use_step_module(mod)
        env_rate(env, 300, 0)
    res: dict[str, dict[str, list]] = {k: {"vehicles_us": [], "steps_per_s": []} for k in impls}
    for r in range(args.repeats):
        finals = {}
        for name in list(impls)[:: 1 if r % 2 == 0 else -1]:
            use_step_module(impls[name])
            us, rate, finals[name] = run(env, args.steps, args.seed)
            res[name]["vehicles_us"].append(us)
            res[name]["steps_per_s"].append(rate)
            print(f"repeat {r} {name:6s}: vehicles {us:6.1f} us/step, env {rate:6.0f} steps/s", flush=True)
        if not np.array_equal(finals["before"], finals["after"]):
            print("WARNING: the two implementations ended with different NPC positions")
    use_step_module(traffic_step)
    out = {}
    for name, r in res.items():
        us, rate = r["vehicles_us"], r["steps_per_s"]
        out[name] = {
            "vehicles_us_per_step": round(statistics.median(us), 1),
            "vehicles_us_range": [round(min(us), 1), round(max(us), 1)],
            "env_steps_per_s": round(statistics.median(rate)),
            "env_steps_per_s_range": [round(min(rate)), round(max(rate))],
        }
    out["vehicle_step_speedup"] = round(
        out["before"]["vehicles_us_per_step"] / out["after"]["vehicles_us_per_step"], 1
    )
    out["env_rate_gain"] = round(out["after"]["env_steps_per_s"] / out["before"]["env_steps_per_s"], 3)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
