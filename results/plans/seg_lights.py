"""When `seg`'s plan says SLOW for a red or yellow light, which light does the route have ahead?
(results/plans/README.md, part 8).

Drives the privileged expert on random routes (never the eval routes) and, every 10 steps, asks `seg`
with reasoner v4's rules; for each plan that slows for a red or yellow traffic light it counts the state
of the route's own next light within 60 m and its distance (5 m bins), or that there is none.
Run: `MUJOCO_GL=egl python results/plans/seg_lights.py [TOWN] [EPISODES]` (default carla_town02 4).
"""

from __future__ import annotations

import sys
from collections import Counter

from covlm_mj.env.drivers.expert import ExpertDriver
from covlm_mj.env.driving_env import DrivingEnv, EnvConfig
from covlm_mj.vlm.backends.base import Query
from covlm_mj.vlm.backends.seg import SegBackend
from covlm_mj.vlm.prompts import DrivingContext
from covlm_mj.vlm.reasoning import reasoner_rules


def slows_for_a_light(plan: str) -> bool:
    """Whether a SLOW plan names a red or yellow traffic light."""
    return "traffic light" in plan and ("red" in plan or "yellow" in plan)


def main(town: str, episodes: int) -> None:
    env = DrivingEnv(EnvConfig(town=town))
    seg = SegBackend(cfg=reasoner_rules("v4"))
    counts: Counter[str] = Counter()
    for seed in range(900, 900 + episodes):
        obs, _ = env.reset(seed=seed)
        driver = ExpertDriver(env)
        for step in range(1500):
            if step % 10 == 0:
                x = env.vlm_inputs(256, 128)
                query = Query(x["views"], DrivingContext(**x["context"]), 0, x["time_s"], rig=x["rig"])
                d = seg.query([query])[0]
                if d.meta_action.name == "SLOW" and slows_for_a_light(d.plan):
                    ahead = env.route_lights.ahead(env.tracker.s, 60.0)
                    own = "none within 60 m" if ahead is None else ahead.state_name
                    counts[own if ahead is None else f"{own} at {5 * round(ahead.distance_m / 5):.0f} m"] += 1
            obs, _, terminated, truncated, _ = env.step(driver(obs))
            if terminated or truncated:
                break
    env.close()
    print(f"{sum(counts.values())} plans slow for a red or yellow light; the route's own light ahead:")
    for own, n in sorted(counts.items(), key=lambda kv: -kv[1]):
        print(f"{n:5d}  {own}")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "carla_town02", int(sys.argv[2]) if len(sys.argv) > 2 else 4)
