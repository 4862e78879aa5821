"""What the traffic lights must show, measured: NPC flow (the longest standstill in 300 s against one light
cycle + 30 s), and the expert against a traffic-blind pure pursuit (SR, collisions, red lights) on
random routes of the seen and unseen towns, lights on ("auto": the town's, else by rule).

    MUJOCO_GL=egl python benchmarks/traffic_lights.py --episodes 50 --out results/lights/flow_and_expert.json
    MUJOCO_GL=egl python benchmarks/traffic_lights.py --cost      # what the lights cost, off / on alternated,
                                                                  # single env and 8 batched worlds
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from covlm_mj.env.drivers.expert import ExpertDriver
from covlm_mj.env.drivers.pure_pursuit import PurePursuitAgent
from covlm_mj.env.driving_env import DrivingEnv, EnvConfig
from covlm_mj.sim.road_users import RoadUsers, road_users_extension
from covlm_mj.sim.traffic.config import TrafficConfig
from covlm_mj.sim.traffic.lights import traffic_lights_extension
from covlm_mj.sim.world import World
from covlm_mj.towns.registry import load_town
from covlm_mj.towns.signals import signal_plan


def npc_flow(town_name: str, seconds: float, seeds: range, density: str) -> dict:
    """The longest time any NPC stood still (no scenario holds them) in `seconds` of traffic, per seed."""
    town = load_town(town_name)
    cfg = TrafficConfig(density=density, lights="auto")
    plan = signal_plan(town.network, "auto")
    world = World(town, extensions=[road_users_extension(cfg), traffic_lights_extension(plan)])
    users = RoadUsers(world, cfg)
    longest = []
    for seed in seeds:
        world.reset(1e4, 1e4, 0.0)  # the ego far outside the town
        users.reset(np.random.default_rng(seed), None)
        veh, worst = users.vehicles, 0.0
        for _ in range(int(seconds / world.dt)):
            users.step()
            world.advance()
            worst = max(worst, float(veh.still_for_s[veh.active & ~veh.state.stopped].max(initial=0.0)))
        longest.append(round(worst, 1))
    return {
        "lights": plan.source, "n_lights": plan.n_heads, "cycle_s_max": float(plan.cycle_s.max(initial=0.0)),
        "bound_s": float(plan.cycle_s.max(initial=0.0)) + 30.0, "longest_still_s": longest,
    }  # fmt: skip


def drivers(town_name: str, episodes: int, seed0: int) -> dict:
    """SR, collision rate and red lights of the expert and of pure pursuit on the same seeded routes."""
    env = DrivingEnv(EnvConfig(town=town_name, traffic=TrafficConfig(lights="auto")))
    out = {}
    for name in ("expert", "pure_pursuit"):
        ends, reds, t0 = [], 0, time.perf_counter()
        for k in range(episodes):
            obs, _ = env.reset(seed=seed0 + k)
            driver = ExpertDriver(env) if name == "expert" else PurePursuitAgent()
            while True:
                obs, _, term, trunc, info = env.step(driver.act(obs))
                if term or trunc:
                    break
            ends.append(info["termination_reason"])
            reds += info["summary"]["red_lights"]
        out[name] = {
            "episodes": episodes, "SR": ends.count("success") / episodes,
            "collision_rate": ends.count("collision") / episodes, "red_lights": reds,
            "endings": {e: ends.count(e) for e in sorted(set(ends))},
            "wall_s": round(time.perf_counter() - t0, 1),
        }  # fmt: skip
    return out


def cost(town_name: str, rounds: int = 3, steps: int = 2000, worlds: int = 8) -> dict:
    """Camera-free env steps/s, single and batched (`worlds` per process), and six-view panorama ms
    (256 x 128) with lights off and on, alternated in one run (the machine's speed drifts: compare only
    within a run)."""
    from covlm_mj.bench.env import env_rate, vec_rate
    from covlm_mj.env.vec_env import BatchedVecEnv

    cfgs = {m: EnvConfig(town=town_name, traffic=TrafficConfig(lights=m)) for m in ("off", "auto")}
    envs = {m: DrivingEnv(cfg) for m, cfg in cfgs.items()}
    rates: dict[str, list[float]] = {m: [] for m in envs}
    batched: dict[str, list[float]] = {m: [] for m in envs}
    views: dict[str, list[float]] = {m: [] for m in envs}
    for r in range(rounds):
        for m, env in envs.items():
            rates[m].append(env_rate(env, steps, seed=10 * r))
            make = lambda cfg=cfgs[m]: BatchedVecEnv([DrivingEnv(cfg) for _ in range(worlds)])  # noqa: E731
            batched[m].append(vec_rate(make, steps // worlds, seed=10 * r))
            env.views(256, 128)
            t0 = time.perf_counter()
            for _ in range(50):
                env.views(256, 128)
            views[m].append(1000.0 * (time.perf_counter() - t0) / 50)

    def change(values: dict[str, list[float]]) -> float:
        return round(float(np.median(values["auto"]) / np.median(values["off"])) - 1.0, 3)

    return {
        "steps_per_s": {m: [round(x) for x in v] for m, v in rates.items()},
        f"batched_{worlds}_world_steps_per_s": {m: [round(x) for x in v] for m, v in batched.items()},
        "panorama_ms": {m: [round(x, 2) for x in v] for m, v in views.items()},
        "steps_per_s_change": change(rates),
        "batched_steps_per_s_change": change(batched),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--towns", default="carla_town02,carla_town03")
    ap.add_argument("--episodes", type=int, default=50)
    ap.add_argument("--seed", type=int, default=3000, help="first route seed (not an eval route's)")
    ap.add_argument("--flow-seeds", type=int, default=3)
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--cost", action="store_true", help="only what the lights cost (seen town)")
    ap.add_argument("--rounds", type=int, default=3, help="--cost: off / on alternations")
    args = ap.parse_args()
    if args.cost:
        print(json.dumps(cost(args.towns.split(",")[0], args.rounds), indent=1))
        return
    result = {}
    for town in args.towns.split(","):
        result[town] = {
            "flow": {d: npc_flow(town, 300.0, range(args.flow_seeds), d) for d in ("regular", "dense")},
            "drivers": drivers(town, args.episodes, args.seed),
        }
        print(json.dumps({town: result[town]}, indent=1))
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(result, indent=1) + "\n")


if __name__ == "__main__":
    main()
