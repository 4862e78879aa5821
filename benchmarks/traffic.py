"""Traffic cost per control step: NPC vehicles + pedestrians update, and World.step with vs without them.

    python benchmarks/traffic.py [--steps 2000] [--repeats 5] [--towns town02 town03]
                                 [--densities regular dense]

The ego follows random routes with the pure-pursuit driver (its time is not counted; after a collision or
at the route's end it starts a new route). Per town and density: the mean time of `RoadUsers.step` (split
into pedestrians, vehicles, mocap writes + collision culling), of `World.step` with the traffic pools, and
of `World.step` in the same town without them; rates are control steps per second. Medians over repeats.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import time

import mujoco
import numpy as np

from covlm_mj.env.drivers.pure_pursuit import PurePursuitAgent
from covlm_mj.sim.road_users import RoadUsers, road_users_extension
from covlm_mj.sim.traffic.config import TrafficConfig
from covlm_mj.sim.world import World
from covlm_mj.towns.registry import load_town


class Driver:
    """Pure pursuit along a route, fed the observation the env would build (15 waypoints, ego frame)."""

    def __init__(self, world: World, rng: np.random.Generator):
        self.world, self.rng, self.agent = world, rng, PurePursuitAgent()
        self.new_route()

    def new_route(self) -> None:
        self.route = self.world.town.planner.random_route(self.rng, 150.0, 400.0)
        (x, y), yaw = self.route.waypoints[0], float(self.route.headings[0])
        self.world.reset(float(x), float(y), yaw)
        self.k = 0

    def act(self) -> tuple[float, float]:
        w = self.world
        x, y, yaw = w.car.pose(w.data)
        wps = self.route.waypoints
        lo = self.k
        self.k = lo + int(np.argmin(np.hypot(*(wps[lo : lo + 20] - (x, y)).T)))
        ahead = wps[self.k : self.k + 15]
        ahead = np.vstack([ahead, np.repeat(ahead[-1:], 15 - len(ahead), axis=0)])
        c, s = math.cos(yaw), math.sin(yaw)
        rel = ahead - (x, y)
        local = np.stack([rel @ (c, s), rel @ (-s, c)], axis=1)
        obs = {"waypoints": local, "vehicle_measures": np.array([0.0, 0.0, w.car.speed(w.data) * 3.6])}
        throttle, steer = self.agent.act(obs)
        return float(throttle), float(steer)

    def done(self) -> bool:
        return self.k >= len(self.route.waypoints) - 3 or self.world.ego_collision() is not None


def timed(obj, name: str, acc: dict) -> None:
    """Wraps obj.name so that its run time accumulates in acc[name]."""
    fn = getattr(obj, name)

    def wrapper(*args, **kwargs):
        t0 = time.perf_counter()
        out = fn(*args, **kwargs)
        acc[name] = acc.get(name, 0.0) + time.perf_counter() - t0
        return out

    setattr(obj, name, wrapper)


def run(world: World, users: RoadUsers | None, steps: int, seed: int) -> dict[str, float]:
    """Mean microseconds per control step of each part over `steps` steps."""
    rng = np.random.default_rng(seed)
    driver = Driver(world, rng)
    acc: dict[str, float] = {}
    if users is not None:
        users.reset(rng, driver.route)
        for obj, name in ((users.pedestrians, "step"), (users.vehicles, "step")):
            timed(obj, name, part := {})
            acc[f"{type(obj).__name__}"] = part
    traffic = world_t = 0.0
    for _ in range(steps):
        throttle, steer = driver.act()
        t0 = time.perf_counter()
        if users is not None:
            users.step()
        t1 = time.perf_counter()
        world.step(throttle, steer)
        t2 = time.perf_counter()
        traffic, world_t = traffic + t1 - t0, world_t + t2 - t1
        if driver.done():
            driver.new_route()
            if users is not None:
                users.reset(rng, driver.route)
    out = {"traffic_us": 1e6 * traffic / steps, "world_us": 1e6 * world_t / steps}
    for key, part in acc.items():
        out[f"{key}_us"] = 1e6 * part.get("step", 0.0) / steps
    if users is not None:
        del users.pedestrians.step, users.vehicles.step  # drop the timers
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--towns", nargs="+", default=["town02", "town03"])
    parser.add_argument("--densities", nargs="+", default=["regular", "dense"])
    args = parser.parse_args()
    print(
        f"# {platform.processor() or platform.machine()}, {os.cpu_count()} cores, mujoco {mujoco.__version__}"
    )
    results: dict[str, dict] = {}
    for town_name in args.towns:
        town = load_town(town_name)
        bare = World(town)
        base = [run(bare, None, args.steps, 100 * r)["world_us"] for r in range(args.repeats)]
        base_us = statistics.median(base)
        results[town_name] = {
            "world_alone_us": round(base_us, 1),
            "world_alone_steps_per_s": round(1e6 / base_us),
        }
        for density in args.densities:
            cfg = TrafficConfig(density=density)
            world = World(town, extensions=[road_users_extension(cfg)])
            users = RoadUsers(world, cfg)
            reps = [run(world, users, args.steps, 100 * r) for r in range(args.repeats)]
            med = {k: statistics.median(r[k] for r in reps) for k in reps[0]}
            total = med["traffic_us"] + med["world_us"]
            results[town_name][density] = {
                "vehicles": cfg.counts[0],
                "pedestrians": cfg.counts[1],
                "traffic_step_us": round(med["traffic_us"], 1),
                "traffic_step_us_spread": [
                    round(min(r["traffic_us"] for r in reps), 1),
                    round(max(r["traffic_us"] for r in reps), 1),
                ],  # fmt: skip
                "vehicles_us": round(med["TrafficManager_us"], 1),
                "pedestrians_us": round(med["PedestrianManager_us"], 1),
                "world_step_us": round(med["world_us"], 1),
                "world_plus_traffic_steps_per_s": round(1e6 / total),
                "rate_vs_world_alone": round(base_us / total, 3),
            }
        print(f"{town_name}: {json.dumps(results[town_name])}")
    print(json.dumps(results))


if __name__ == "__main__":
    main()
