"""When `seg`'s plan says SLOW for a red or yellow light, which light does the route have ahead? And when
the route's own light is red within 30 m, does the plan slow for it? (results/plans/README.md, parts 8-9).

Drives the privileged expert on random routes (never the eval routes) and, every 10 steps, asks `seg`
with each reasoner's rules on the same images; for each plan that slows for a red or yellow traffic light
it counts the state of the route's own next light within 60 m and its distance (5 m bins), or that there
is none, and it counts the moments whose own light is red within 30 m and whose plan does not slow for
a light. Run: `MUJOCO_GL=egl python results/plans/seg_lights.py [TOWN] [EPISODES] [REASONERS]` (default
carla_town02 4 v4,v5).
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

MISS_WITHIN_M = 30.0


def slows_for_a_light(plan: str) -> bool:
    """Whether a SLOW plan names a red or yellow traffic light."""
    return "traffic light" in plan and ("red" in plan or "yellow" in plan)


def main(town: str, episodes: int, reasoners: list[str]) -> None:
    env = DrivingEnv(EnvConfig(town=town))
    segs = {r: SegBackend(cfg=reasoner_rules(r)) for r in reasoners}
    counts: dict[str, Counter[str]] = {r: Counter() for r in reasoners}
    missed, own_red = Counter(), 0
    for seed in range(900, 900 + episodes):
        obs, _ = env.reset(seed=seed)
        driver = ExpertDriver(env)
        for step in range(1500):
            if step % 10 == 0:
                x = env.vlm_inputs(256, 128)
                query = Query(x["views"], DrivingContext(**x["context"]), 0, x["time_s"], rig=x["rig"])
                ahead = env.route_lights.ahead(env.tracker.s, 60.0)
                red = ahead is not None and ahead.state_name == "red" and ahead.distance_m <= MISS_WITHIN_M
                own_red += red
                for r, seg in segs.items():
                    d = seg.query([query])[0]
                    slows = d.meta_action.name == "SLOW" and slows_for_a_light(d.plan)
                    missed[r] += red and not slows
                    if slows:
                        own = "none within 60 m" if ahead is None else ahead.state_name
                        bin_m = "" if ahead is None else f" at {5 * round(ahead.distance_m / 5):.0f} m"
                        counts[r][own + bin_m] += 1
            obs, _, terminated, truncated, _ = env.step(driver(obs))
            if terminated or truncated:
                break
    env.close()
    for r in reasoners:
        wrong = sum(n for own, n in counts[r].items() if own.startswith(("none", "green")))
        total = sum(counts[r].values())
        print(f"reasoner {r}: {total} plans slow for a red or yellow light, {wrong} of them with no light or")
        print(f"  a green one on the route; {missed[r]} of the {own_red} moments with the route's light red")
        print(f"  within {MISS_WITHIN_M:.0f} m get no such plan. The route's own light ahead:")
        for own, n in sorted(counts[r].items(), key=lambda kv: -kv[1]):
            print(f"{n:5d}  {own}")


if __name__ == "__main__":
    args = sys.argv[1:]
    main(
        args[0] if args else "carla_town02",
        int(args[1]) if len(args) > 1 else 4,
        (args[2] if len(args) > 2 else "v4,v5").split(","),
    )
