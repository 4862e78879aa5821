"""CPU time per env step of each part of DrivingEnv.step (camera-free, regular traffic), one core.

    MUJOCO_GL=egl python benchmarks/step_breakdown.py [--town town02] [--steps 3000]

The parts are timed with process_time around the env's own methods (the pure-pursuit driver excluded);
`world.step` is the mj_step floor, `road_users.step` the traffic, the rest env bookkeeping.
"""

from __future__ import annotations

import argparse
import json
import time

import covlm_mj.sim.traffic.step as traffic_step
from covlm_mj.bench.env import env_rate, make_env


def _timed(obj, name: str, key: str, acc: dict) -> None:
    fn = getattr(obj, name)

    def wrapper(*args, **kwargs):
        t0 = time.process_time()
        out = fn(*args, **kwargs)
        acc[key] = acc.get(key, 0.0) + time.process_time() - t0
        return out

    setattr(obj, name, wrapper)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--town", default="town02")
    parser.add_argument("--steps", type=int, default=3000)
    args = parser.parse_args()
    env, acc = make_env(args.town, "regular"), {}
    _timed(env, "step", "env.step (total)", acc)
    _timed(env.world, "step", "world.step (mj_step)", acc)
    _timed(env.road_users, "step", "road_users.step (traffic)", acc)
    _timed(env.road_users.vehicles, "step", "  vehicles", acc)
    _timed(env.road_users.pedestrians, "step", "  pedestrians", acc)
    _timed(traffic_step, "_plan", "  vehicles: IDM plan", acc)
    for name in ("_read_state", "_observation", "_info", "_termination"):
        _timed(env, name, name, acc)
    env_rate(env, 300, 0)  # warm-up
    acc.clear()
    env_rate(env, args.steps, 1)
    print(json.dumps({k: round(1e6 * v / args.steps, 1) for k, v in acc.items()} | {"unit": "us per step"}))


if __name__ == "__main__":
    main()
