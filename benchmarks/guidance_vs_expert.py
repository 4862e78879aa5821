"""How good is the guidance? The expert drives the eval routes; every N steps the `seg` reasoner (with and
without the route hint) and the `oracle` are asked, and each meta-action is checked against what the
expert actually does at that moment, with the `relative` agreement that the consistency loss trains:
relative_agreement(expert action, route-following reference, meta-action). If the plans often disagree
with a driver that completes every route, binding the policy to them hurts.

    MUJOCO_GL=egl python benchmarks/guidance_vs_expert.py --town town02 --routes 10 --out results/guidance
"""

from __future__ import annotations

import argparse
import json
import time
from collections import Counter
from pathlib import Path

from covlm_mj.env.drivers.expert import ExpertDriver
from covlm_mj.env.drivers.pure_pursuit import PurePursuitAgent
from covlm_mj.env.driving_env import DrivingEnv
from covlm_mj.evaluation.routes import load_eval_routes
from covlm_mj.rl.consistency import relative_agreement
from covlm_mj.sim.traffic_config import TrafficConfig
from covlm_mj.towns.registry import load_town
from covlm_mj.vlm.backends.base import Query
from covlm_mj.vlm.backends.oracle import OracleBackend
from covlm_mj.vlm.backends.seg import SegBackend
from covlm_mj.vlm.meta_actions import MetaAction
from covlm_mj.vlm.prompts import NO_ROUTE_HINT

REASONERS = ("seg", "seg_no_route_hint", "oracle")


def measure(town: str, routes: int, every: int, density: str) -> dict:
    """Per reasoner: queries, agreement with the expert, and the meta-action counts."""
    env = DrivingEnv(town=town, traffic=TrafficConfig(density=density))
    route_set = load_eval_routes(load_town(town))
    backends = {"seg": SegBackend(), "seg_no_route_hint": SegBackend(), "oracle": OracleBackend()}
    pursuit, expert = PurePursuitAgent(), ExpertDriver()
    agree = Counter()
    said = {name: Counter() for name in REASONERS}
    agree_by = {name: Counter() for name in REASONERS}
    queries = 0
    start = time.perf_counter()
    for entry in route_set.routes[:routes]:
        obs, _ = env.reset(seed=entry.seed, options={"route": entry.route})
        expert.reset(env)
        for b in backends.values():
            b.reset()
        step = 0
        while True:
            action = expert.act(obs)
            if step % every == 0:
                queries += 1
                inputs = env.vlm_inputs(256, 128, privileged=True)
                reference = [pursuit.act(obs)[1], env.speed_kmh]
                for name, backend in backends.items():
                    x = inputs
                    if name == "seg_no_route_hint":
                        x = {**inputs, "context": {**inputs["context"], "next_option": NO_ROUTE_HINT}}
                    meta = int(backend.query([Query.from_inputs(x)])[0].meta_action)
                    ok = relative_agreement(action, reference, meta)
                    agree[name] += ok
                    said[name][MetaAction(meta).name] += 1
                    agree_by[name][MetaAction(meta).name] += ok
            obs, _, terminated, truncated, _ = env.step(action)
            step += 1
            if terminated or truncated:
                break
    env.close()
    out = {"town": town, "density": density, "routes": routes, "every_n_steps": every, "queries": queries}
    out["seconds"] = round(time.perf_counter() - start, 1)
    for name in REASONERS:
        per = {m: round(agree_by[name][m] / n, 3) for m, n in said[name].items()}
        rate = round(agree[name] / queries, 3)
        out[name] = {"agreement": rate, "said": dict(said[name]), "agreement_by": per}
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--town", action="append", default=None)
    p.add_argument("--routes", type=int, default=10)
    p.add_argument("--every", type=int, default=10)
    p.add_argument("--density", default="regular")
    p.add_argument("--out", type=Path, default=None)
    args = p.parse_args()
    results = [measure(t, args.routes, args.every, args.density) for t in args.town or ["town02", "town03"]]
    text = json.dumps(results, indent=2)
    print(text)
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "guidance_vs_expert.json").write_text(text + "\n")


if __name__ == "__main__":
    main()
